# The command-line program. Everything but main() is in libraries, so tests can reach the
# sweep parser and the contact sheet without running the executable.
# lr_lens_commands: the lens commands (info, focus, drawings, ray dumps) and what they share;
# they need the lens rooms and image I/O only, so their tests link nothing of the renderer.
add_library(lr_lens_commands STATIC
  aperture_mask.cpp
  json_text.cpp
  lens_commands.cpp
  lens_drawing_commands.cpp
  lens_tool_options.cpp
  ray_dump.cpp)
target_link_libraries(lr_lens_commands PUBLIC lr_lens_tools lr_io CLI11::CLI11 PRIVATE lr_warnings)

add_library(lr_app STATIC
  config_file.cpp
  contact_sheet.cpp
  image_writer.cpp
  interrupts.cpp
  lens_scaling.cpp
  memory_budget.cpp
  merge_command.cpp
  option_values.cpp
  options.cpp
  output_files.cpp
  partial_render_file.cpp
  render_command.cpp
  render_plan.cpp
  render_stats.cpp
  run_identity.cpp
  scene_setup.cpp
  slurm_command.cpp
  slurm_script.cpp
  startup.cpp
  sweep.cpp)
target_link_libraries(lr_app
  PUBLIC lr_lens_commands lr_render lr_io lr_scene lr_camera lr_lens_tools lr_core CLI11::CLI11 TBB::tbb
  PRIVATE lr_warnings)

add_executable(lensrender main.cpp)
target_link_libraries(lensrender PRIVATE lr_app lr_warnings)
