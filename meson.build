project('folia', 'c',
  version : '0.8.0',
  license : 'MIT',
  meson_version : '>= 1.0',
  default_options : ['c_std=c17', 'warning_level=2', 'buildtype=release',
                     'default_library=both'])

cc = meson.get_compiler('c')
# POSIX 2008 plus M_PI and friends under -std=c17
add_project_arguments('-D_DEFAULT_SOURCE', language : 'c')
# Messages are cut to their buffers on purpose (snprintf); that is not a bug to warn about.
add_project_arguments('-Wno-format-truncation', language : 'c')
# sqrt and friends never set errno here (nothing reads it), so gcc need not guard each
# sqrt with a call path for negative arguments (the force kernel's inner loop).
add_project_arguments('-fno-math-errno', language : 'c')
# No fused multiply-adds the source does not spell out: the vector force kernel
# (src/cells/peri_kernels.c) gives bitwise the results of the scalar one only if neither is
# contracted, whatever the target.
add_project_arguments('-ffp-contract=off', language : 'c')

omp = dependency('openmp')
# GSL without its reference CBLAS (gsl.pc adds -lgslcblas): OpenBLAS provides CBLAS.
gsl = declare_dependency(dependencies : dependency('gsl').partial_dependency(compile_args : true, includes : true),
                         link_args : ['-lgsl'])
lapacke = dependency('lapacke')
# The OpenMP build of OpenBLAS, so BLAS threads share the OpenMP pool instead of
# fighting it (Debian: libopenblas-openmp-dev).
openblas = dependency('openblas')
# Serial HDF5 by name: once petsc-dev is installed, pkg-config 'hdf5' is the OpenMPI build.
hdf5 = dependency('hdf5-serial')   # libhdf5-dev
inih = dependency('inih')
m = cc.find_library('m')
# The tissue stage: PETSc and SLEPc from Debian (petsc-dev, slepc-dev) and their OpenMPI.
# libpetsc_real itself needs libhdf5_openmpi; folia's own HDF5 calls bind to the serial
# library above, which is linked first (tests/test_tissue.c checks which one answers).
# MPI (Debian's OpenMPI, libopenmpi-dev): the clones of an ensemble over the ranks of
# `mpirun -np N folia run` (src/run/distribute.c), and the tissue stage's solvers.  auto builds
# with it when found; -Dmpi=disabled builds a folia that runs in one process only.
mpi = dependency('mpi', language : 'c', required : get_option('mpi'))
have_mpi = mpi.found()
petsc = dependency('PETSc', required : get_option('tissue'))
slepc = dependency('SLEPc', required : get_option('tissue'))
have_tissue = petsc.found() and slepc.found() and have_mpi
if get_option('tissue').enabled() and not have_mpi
  error('the tissue stage (-Dtissue=enabled) needs MPI: drop -Dmpi=disabled')
endif

git_rev = run_command('git', '-C', meson.project_source_root(), 'rev-parse', '--short', 'HEAD',
                      check : false)
conf = configuration_data()
conf.set_quoted('FOL_VERSION', meson.project_version())
conf.set('FOL_HAVE_TISSUE', have_tissue ? 1 : 0)
conf.set('FOL_HAVE_MPI', have_mpi ? 1 : 0)
conf.set_quoted('FOL_GIT_REV', git_rev.returncode() == 0 ? git_rev.stdout().strip() : 'unknown')
conf.set_quoted('FOL_SOURCE_DIR', meson.project_source_root())
conf.set_quoted('FOL_DATA_DIR', get_option('prefix') / get_option('datadir') / 'folia')
conf.set_quoted('FOL_SCENE_DIR', get_option('prefix') / get_option('datadir') / 'folia' / 'scenes')
configure_file(output : 'folia_config.h', configuration : conf)

inc = include_directories('include', 'src', '.')
deps = [omp, gsl, lapacke, openblas, hdf5, inih, m]
if have_tissue
  deps += [petsc, slepc]
endif
if have_mpi
  deps += [mpi]
endif

subdir('src')
subdir('tests')
subdir('bench')

install_headers(folia_headers, subdir : 'folia')
install_subdir('data/scenes', install_dir : get_option('datadir') / 'folia')
install_data('python/folia_plot.py', 'python/folia_results.py', install_dir : get_option('datadir') / 'folia')
pkg = import('pkgconfig')
pkg.generate(libfolia_shared, name : 'folia', description : 'folia: oriented cell division and cerebellar folding',
             requires_private : ['gsl', 'lapacke', 'openblas', 'hdf5-serial', 'inih'] + (have_tissue ? ['PETSc', 'SLEPc'] : [])
                                + (have_mpi ? ['ompi-c'] : []))
