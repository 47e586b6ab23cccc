folia_sources += files(
  'tissue_params.c',
  'param_table.c',
  'scene.c',
)
