folia_sources += files(
  'clone.c',
  'grid.c',
  'peri.c',
  'peri_sell.c',
  'relax.c',
  'vmf.c',
  'growth.c',
  'step_record.c',
  'sim.c',
  'fit.c',
  'quality.c',
  'ensemble.c',
)
