// Compressed glTF geometry for the glTF loader: KHR_draco_mesh_compression (per primitive,
// through Google's Draco decoder) and EXT_meshopt_compression (per bufferView, through
// meshoptimizer's decoders). Every size in the file is checked before a decoder runs or
// anything is allocated; a stream that does not decode is an InputError "path: what".
#pragma once
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tinygltf {
class Model;
struct Primitive;
}  // namespace tinygltf

namespace lr {

// What tinygltf 2.7 refuses in compressed files, taken out before it parses them and put
// back after (restore_after_tinygltf):
//  - an EXT_meshopt_compression fallback buffer (marked "fallback": true, the uncompressed
//    bytes for loaders without the extension) usually has no data: in a .gltf that is "'uri'
//    is missing", in a .glb tinygltf copies the BIN chunk into it and fails when the fallback
//    is the longer. lensrender decodes the compressed views and never reads a fallback, so
//    each is handed to tinygltf as a one-byte data URI;
//  - a KHR_draco_mesh_compression primitive's indices accessor has no bufferView (its
//    indices are in the Draco stream), which tinygltf calls "accessor[N] invalid bufferView":
//    the primitive's "indices" is hidden from it.
struct TinygltfWorkarounds {
  std::vector<int> meshopt_fallbacks;
  struct Indices {
    int mesh, primitive, accessor;
  };
  std::vector<Indices> draco_indices;
};

// The file (.gltf or .glb) rewritten so, or nullopt when it needs nothing (or is not valid
// JSON: tinygltf then says what is wrong).
std::optional<std::string> prepare_for_tinygltf(std::string_view file, TinygltfWorkarounds* workarounds);
// Empties the fallback buffers and gives the Draco primitives their indices back.
void restore_after_tinygltf(tinygltf::Model& model, const TinygltfWorkarounds& workarounds);

// Decodes every bufferView with EXT_meshopt_compression (modes ATTRIBUTES, TRIANGLES and
// INDICES; filters NONE, OCTAHEDRAL, QUATERNION and EXPONENTIAL) into a buffer of its own,
// appended to model.buffers, and points the view at it: accessors then read decoded bytes.
void decode_meshopt_views(tinygltf::Model& model, const std::string& path);

// A KHR_draco_mesh_compression primitive's accessors, decoded: accessor index -> its `count`
// elements, packed tightly in the accessor's own componentType and type (as a bufferView
// without stride would hold them). The primitive's indices accessor gets the mesh's faces.
using DecodedAccessors = std::map<int, std::vector<unsigned char>>;

// Decodes the primitive's Draco stream (`what` names the primitive in messages). The
// model's bufferViews must have been checked to lie inside their buffers.
DecodedAccessors decode_draco_primitive(const tinygltf::Model& model, const tinygltf::Primitive& primitive,
                                        const std::string& path, const std::string& what);

}  // namespace lr
