# One .c per module (see doc/ and DESIGN), bottom to top.
folia_sources = files(
  'error.c',
  'clone.c',
  'linalg.c',
  'rng.c',
  'grid.c',
  'peri.c',
  'peri_sell.c',
  'relax.c',
  'growth.c',
  'bytes.c',
  'step_record.c',
  'tissue_record.c',
  'sim.c',
  'fit.c',
  'quality.c',
  'ensemble.c',
  'stability.c',
  'spline.c',
  'tissue_elem.c',
  'tissue_params.c',
  'tissue_curved.c',
  have_tissue ? ['tissue.c', 'tissue_post.c'] : 'tissue_none.c',
  'scene.c',
  'io.c',
  'progress.c',
  'frames.c',
  'results.c',
  'results_info.c',
  'checkpoint.c',
  'stages.c',
  'mpi.c',
  'distribute.c',
  'tissue_stage.c',
  'run.c',
)

folia_objs = static_library('folia_objs', folia_sources,
  include_directories : inc, dependencies : deps, pic : true)
libfolia_static = static_library('folia', objects : folia_objs.extract_all_objects(recursive : false),
  include_directories : inc, dependencies : deps, install : true)
libfolia_shared = shared_library('folia', objects : folia_objs.extract_all_objects(recursive : false),
  include_directories : inc, dependencies : deps, install : true, version : meson.project_version())
folia_dep = declare_dependency(link_with : libfolia_static, include_directories : inc, dependencies : deps)

folia_exe = executable('folia',
  files('cli/main.c', 'cli/cli_run.c', 'cli/cli_info.c', 'cli/cli_vmf.c', 'cli/cli_stability.c',
        'cli/cli_plot.c', 'cli/cli_util.c', 'cli/cli_tissue.c',
        'cli/cli_export.c'),
  dependencies : folia_dep, install : true)
