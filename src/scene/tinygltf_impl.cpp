// tinygltf's implementation (see tinygltf_impl.h for why it is compiled here). Built as
// Debian's libtinygltf.so was, without the sanitizers' and the fuzzer's instrumentation
// (src/scene/CMakeLists.txt); stb_image is left out, as images go through OpenImageIO.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>

#include "scene/tinygltf_impl.h"

namespace lr {

void link_tinygltf_implementation() {}

}  // namespace lr
