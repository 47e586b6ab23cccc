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
# This layer's public headers (installed; the library's interface)
folia_headers += files(
  '../../include/folia/run.h',
)
