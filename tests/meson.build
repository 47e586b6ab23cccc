criterion = dependency('criterion')

# One Criterion executable per module (tests/test_<name>.c), plus end-to-end tests.
# Each helper/issue appends its suite here.
test_suites = [
  'error',
  'grid',
  'peri',
  'relax',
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
]

test_env = environment()
test_env.set('OMP_NUM_THREADS', '2')
test_env.set('FOLIA_EXE', folia_exe.full_path())
test_env.set('FOLIA_SOURCE_ROOT', meson.project_source_root())

foreach t : test_suites
  exe = executable('test_' + t, 'test_' + t + '.c',
    dependencies : [folia_dep, criterion], include_directories : inc)
  test(t, exe, env : test_env, timeout : 600, depends : folia_exe,
       args : ['--jobs', '1'])
endforeach
