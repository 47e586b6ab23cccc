folia_sources += files(
  'tissue_record.c',
  'spline.c',
  'tissue_elem.c',
  'tissue_curved.c',
  'tissue_column.c',
  'tissue_reduced.c',
  'tissue_reduced_ring.c',
  have_tissue ? ['tissue_petsc.c', 'tissue_mesh.c', 'tissue_assemble.c', 'tissue_step.c', 'tissue_gather.c',
                 'tissue_onset.c', 'tissue_post.c'] : 'tissue_none.c',
)
# This layer's public headers (installed; the library's interface)
folia_headers += files(
  '../../include/folia/tissue.h',
)
