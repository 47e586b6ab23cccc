folia_sources += files(
  'frames.c',
  'results.c',
  'results_info.c',
  'checkpoint.c',
  'stages.c',
  'distribute.c',
  'tissue_stage.c',
  'run.c',
)
