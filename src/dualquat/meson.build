# Every Python file of the package is installed by install_subdir in the top-level
# meson.build; this file builds the compiled core only.
py.extension_module(
  '_kernels',
  '_core/kernels.c',
  dependencies: [numpy_dep],
  c_args: ['-O3', '-fno-math-errno'],
  install: true,
  subdir: 'dualquat/_core',
)
