# The library, one folder per layer, bottom to top: a folder uses only itself and the
# folders before it in `layers` (tests/test_layers.py checks; doc/code.md "The layers").
folia_sources = []
folia_headers = []
layers = ['core', 'params', 'cells', 'stability', 'tissue', 'run']
foreach layer : layers
  subdir(layer)
endforeach

# Hidden by default: the shared library exports the FOL_API functions of include/folia/ only.
folia_objs = static_library('folia_objs', folia_sources,
  include_directories : inc, dependencies : deps, pic : true, gnu_symbol_visibility : 'hidden')
libfolia_static = static_library('folia', objects : folia_objs.extract_all_objects(recursive : false),
  include_directories : inc, dependencies : deps, install : true)
libfolia_shared = shared_library('folia', objects : folia_objs.extract_all_objects(recursive : false),
  include_directories : inc, dependencies : deps, install : true, version : meson.project_version())
folia_dep = declare_dependency(link_with : libfolia_static, include_directories : inc, dependencies : deps)

folia_exe = executable('folia',
  files('cli/main.c', 'cli/cli_run.c', 'cli/cli_info.c', 'cli/cli_vmf.c', 'cli/cli_stability.c',
        'cli/cli_plot.c', 'cli/cli_util.c', 'cli/cli_tissue.c',
        'cli/cli_export.c', 'cli/cli_help.c'),
  dependencies : folia_dep, install : true)
