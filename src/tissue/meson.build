folia_sources += files(
  'tissue_record.c',
  'spline.c',
  'tissue_elem.c',
  'tissue_curved.c',
  have_tissue ? ['tissue.c', 'tissue_post.c'] : 'tissue_none.c',
)
