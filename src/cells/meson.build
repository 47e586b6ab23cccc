folia_sources += files(
  'clone.c',
  'grid.c',
  'peri_bound.c',
  'peri.c',
  'peri_kernels.c',
  'relax_work.c',
  'relax_adr.c',
  'relax_overdamped.c',
  'relax.c',
  'vmf.c',
  'growth.c',
  'step_record.c',
  'sim.c',
  'fit.c',
  'quality.c',
  'ensemble.c',
)
# This layer's public headers (installed; the library's interface)
folia_headers += files(
  '../../include/folia/kernel.h',
  '../../include/folia/clone.h',
  '../../include/folia/step_record.h',
  '../../include/folia/vmf.h',
  '../../include/folia/fit.h',
  '../../include/folia/sim.h',
  '../../include/folia/quality.h',
  '../../include/folia/ensemble.h',
)
