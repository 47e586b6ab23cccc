folia_sources += files(
  'stability.c',
)
