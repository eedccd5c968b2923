// The render command's load step: the scene with its --env, the camera placement, the BVH,
// and what needs them — autofocus (--focus-on) and each image's final lens figures.
#pragma once
#include <memory>

#include "app/render_plan.h"
#include "core/transform.h"
#include "scene/accel.h"
#include "scene/scene.h"

namespace lr {

struct LoadedScene {
  Scene scene;
  std::unique_ptr<Accel> accel;  // built over `scene`, which therefore never moves
  Mat4 world_from_film;          // the film centre's frame
};

// Whether anything in the scene emits: a punctual light, the environment, an emissive mesh.
bool scene_has_light(const Scene& scene);

// Loads the scene, applies --env, checks the files it reads against the plan's outputs,
// prints its warnings, places the camera and builds the BVH. The files the scene read (its
// buffers, textures, material libraries) become plan.scene_files and join plan.inputs.
std::unique_ptr<const LoadedScene> load_planned_scene(RenderPlan& plan);

// For a command that needs the run identity without rendering (slurm): loads the scene
// (without the BVH) only to set plan.scene_files as load_planned_scene does.
void find_scene_files(RenderPlan& plan);

// Autofocus (--focus-on) of every image, then each image's film distance, stop, f-number
// and focus distance from its final lens.
void focus_planned_images(RenderPlan& plan, const LoadedScene& loaded);

}  // namespace lr
