folia_sources += files(
  'error.c',
  'linalg.c',
  'rng.c',
  'bytes.c',
  'io.c',
  'progress.c',
  'mpi.c',
)
# This layer's public headers (installed; the library's interface)
folia_headers += files(
  '../../include/folia/api.h',
  '../../include/folia/error.h',
  '../../include/folia/io.h',
  '../../include/folia/mpi.h',
  '../../include/folia/rng.h',
)
