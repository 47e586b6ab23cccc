folia_sources += files(
  'tissue_params.c',
  'scene.c',
)
