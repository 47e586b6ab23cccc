folia_sources += files(
  'tissue_params.c',
  'param_table.c',
  'scene.c',
)
# This layer's public headers (installed; the library's interface)
folia_headers += files(
  '../../include/folia/params.h',
  '../../include/folia/tissue_params.h',
  '../../include/folia/scene.h',
)
