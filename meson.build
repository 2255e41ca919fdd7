project(
  'dualquat',
  'c',
  version: '0.1.0',
  license: 'BSD-3-Clause',
  meson_version: '>= 1.2.0',
  default_options: ['c_std=c11', 'buildtype=release', 'b_ndebug=if-release'],
)

py = import('python').find_installation(pure: false)
numpy_dep = dependency('numpy')

subdir('src/dualquat')

# Install the pure-Python part of the package as it is in the tree, so that a new
# module needs no edit here.
install_subdir(
  'src/dualquat',
  install_dir: py.get_install_dir(),
  exclude_files: ['meson.build', '_core/kernels.c', '_core/kernels_impl.h', '_core/handeye_impl.h'],
)
