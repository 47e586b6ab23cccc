# Benchmark programs: each prints one JSON object per line; none asserts time.
bench_programs = [
  'fit',
  'mech',
  'stability',
  'vmf', 'clone',
  'tradeoff',
  'kernel_loop',
]
if have_tissue
  bench_programs += ['tissue']
endif
foreach b : bench_programs
  executable('bench_' + b, 'bench_' + b + '.c', dependencies : folia_dep)
endforeach
