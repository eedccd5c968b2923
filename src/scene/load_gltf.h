// glTF 2.0 (.gltf with external or data-URI buffers, .glb) into a Scene.
#pragma once
#include <string>
#include <string_view>

#include "scene/load_scene.h"
#include "scene/scene.h"

namespace lr {

// Meshes: one lr::Mesh per triangle primitive (a glTF mesh's primitives may use different
// materials); a glTF mesh placed by several nodes becomes several MeshInstances of the same
// lr::Mesh. TRIANGLE_STRIP and TRIANGLE_FAN are converted; points and lines are skipped
// with a warning naming the mesh. A primitive without a material gets material -1 (the
// renderer's grey diffuse), not glTF's white-metal default.
// Cameras: every node with a camera gives a CameraPlacement named after the node (or the
// camera when the node has no name), with the camera's own name beside it, the node's scale
// removed. options.scene_scale_m scales the whole scene about the origin.
// Compressed meshes (KHR_draco_mesh_compression, EXT_meshopt_compression) are decoded
// (gltf_compression.h); a stream that does not decode is an InputError like any other.
// Throws InputError "path: what" for anything malformed that tinygltf lets through:
// out-of-range indices, non-finite positions or transforms, node cycles, views past the end
// of their buffer, missing texture files (unless options.allow_missing_textures).
// Only regular files are read (the glTF, its buffers and images): a uri naming a directory,
// a FIFO or a device is an InputError, as is any file over 4 GiB.
Scene load_gltf(const std::string& path, const LoadOptions& options = {});
// The same from the file's bytes (.glb when they start with "glTF"); `path` names it in
// messages, and external uris are resolved against its folder.
Scene load_gltf_from_memory(std::string_view bytes, const std::string& path, const LoadOptions& options = {});

}  // namespace lr
