folia_sources += files(
  'stability.c',
)
# This layer's public headers (installed; the library's interface)
folia_headers += files(
  '../../include/folia/stability.h',
)
