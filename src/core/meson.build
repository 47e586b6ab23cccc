folia_sources += files(
  'error.c',
  'linalg.c',
  'rng.c',
  'bytes.c',
  'io.c',
  'progress.c',
  'mpi.c',
)
