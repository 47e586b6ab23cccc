criterion = dependency('criterion')

# One Criterion executable per module (tests/test_<name>.c), plus end-to-end tests.
# Each helper/issue appends its suite here.
test_suites = [
  'error',
  'grid',
  'peri',
  'relax', 'overdamped',
  'clone',
  'linalg_kernels',
  'linalg',
  'fit',
  'ensemble',
  'scene',
  'run',
  'cli', 'plot',
  'stability',
  'rng', 'growth', 'sim',
  'faults', 'kill',
  'extremes', 'presets', 'validity',
  'spline',
  'tissue_reduced',
  'export',
]
if have_tissue
  test_suites += ['tissue', 'tissue_stage', 'tissue_curved']
endif
if have_mpi
  test_suites += ['distribute']
endif

test_env = environment()
test_env.set('OMP_NUM_THREADS', '2')
test_env.set('FOLIA_EXE', folia_exe.full_path())
test_env.set('FOLIA_SOURCE_ROOT', meson.project_source_root())
# PETSc's OpenMPI refuses to run as root (CI containers) without these two
test_env.set('OMPI_ALLOW_RUN_AS_ROOT', '1')
test_env.set('OMPI_ALLOW_RUN_AS_ROOT_CONFIRM', '1')

foreach t : test_suites
  exe = executable('test_' + t, 'test_' + t + '.c',
    dependencies : [folia_dep, criterion], include_directories : inc)
  test(t, exe, env : test_env, timeout : 600, depends : folia_exe,
       args : ['--jobs', '1'])
endforeach

# The layering of src/ and the public API (tests/test_layers.py), and the installed library
# as a program outside the project uses it (tests/test_install.sh).
python3 = find_program('/usr/bin/python3', 'python3')
test('layers', python3, args : [files('test_layers.py'), meson.project_source_root(), meson.project_build_root()],
     depends : [folia_exe, libfolia_static, libfolia_shared], timeout : 120)
# LICENSE, CITATION.cff and CHANGELOG.md against meson.build's version and license
test('project_files', python3, args : [files('test_project_files.py'), meson.project_source_root()], timeout : 60)
test('install', find_program('sh'), args : [files('test_install.sh'), meson.project_build_root(), meson.project_source_root()],
     env : test_env, depends : [folia_exe, libfolia_static, libfolia_shared], timeout : 300)
