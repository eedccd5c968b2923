// tinygltf's implementation lives in lr_scene (tinygltf_impl.cpp), not in Debian's
// libtinygltf.so: libdraco.so (KHR_draco_mesh_compression) exports a tinygltf of its own,
// another version with other struct layouts, and the dynamic linker binds each call to the
// first library in the link order that defines it (a test binary that named Draco first
// crashed in its first glTF load). Definitions in the program's own objects always win.
#pragma once

namespace lr {

// Does nothing. load_gltf.cpp calls it so that the linker always takes tinygltf_impl.o from
// the archive, even where a shared library defining tinygltf's symbols came first.
void link_tinygltf_implementation();

}  // namespace lr
