folia_sources += files(
  'frames.c',
  'results.c',
  'tissue_results.c',
  'checkpoint.c',
  'cells_common.c',
  'distribute.c',
  'stages.c',
  'tissue_stage.c',
  'results_info.c',
  'run.c',
)
