// lensrender.render: the render command (app/render_command.h run_render) with its options
// given as keyword arguments, which become the command line's arguments and are parsed by
// the CLI's own option code. The run goes on a thread of its own without the GIL, while the
// calling thread waits for it, reports progress and watches for Ctrl-C (Python runs its
// signal handlers only on the main thread, between bytecodes: PyErr_CheckSignals).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <future>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/numpy.h>

#include "app/image_writer.h"
#include "app/options.h"
#include "app/render_command.h"
#include "io/output_file.h"
#include "python/bindings.h"

namespace lr::python {
namespace {

// A keyword argument's value as the command line spells it. Floats by repr (the shortest text
// that reads back to the same double), sequences comma-separated (look_from=(0, 1, 5)).
std::string argument_text(const std::string& key, const py::handle& value) {
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(value) || py::isinstance<py::float_>(value)) return py::repr(value).cast<std::string>();
  if (py::hasattr(value, "__fspath__")) return py::module_::import("os").attr("fspath")(value).cast<std::string>();
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    std::string text;
    for (const py::handle& item : value) text += (text.empty() ? "" : ",") + argument_text(key, item);
    return text;
  }
  throw py::value_error(key + ": cannot be given as " + std::string(py::str(value.get_type())));
}

// keyword -> --keyword-with-dashes=VALUE; True -> the flag; False and None -> nothing.
void add_argument(std::vector<std::string>& arguments, std::string key, const py::handle& value) {
  if (value.is_none()) return;
  const std::string text = argument_text(key, value);
  std::replace(key.begin(), key.end(), '_', '-');
  if (py::isinstance<py::bool_>(value)) {
    if (value.cast<bool>()) arguments.push_back("--" + key);
    return;
  }
  arguments.push_back("--" + key + "=" + text);
}

// resolution=(w, h) or "WxH".
std::string resolution_text(const py::handle& value) {
  if (py::isinstance<py::tuple>(value) || py::isinstance<py::list>(value)) {
    const auto sequence = py::reinterpret_borrow<py::sequence>(value);
    if (sequence.size() != 2) throw py::value_error("resolution: expected (width, height)");
    return argument_text("resolution", sequence[0]) + "x" + argument_text("resolution", sequence[1]);
  }
  return argument_text("resolution", value);
}

// One image as run_render's hook hands it over, developed.
struct RenderedImage {
  ImageRgb image;
  AovImage aovs;
  ImageMetadata metadata;
};

py::array_t<float> image_array(const ImageRgb& image) {
  py::array_t<float> array({py::ssize_t(image.height), py::ssize_t(image.width), py::ssize_t(3)});
  float* out = array.mutable_data();
  for (const Rgb& p : image.pixels) *out++ = p.x, *out++ = p.y, *out++ = p.z;
  return array;
}

py::dict aov_arrays(const AovImage& aovs) {
  py::dict result;
  const size_t channels = aovs.channels.size();
  for (size_t c = 0; c < channels; ++c) {
    py::array_t<float> plane({py::ssize_t(aovs.height), py::ssize_t(aovs.width)});
    float* out = plane.mutable_data();
    for (size_t i = c; i < aovs.pixels.size(); i += channels) *out++ = aovs.pixels[i];
    result[py::str(aovs.channels[c])] = plane;
  }
  return result;
}

py::dict metadata_dict(const ImageMetadata& md) {
  py::dict result;
  for (const auto& [name, value] : md.strings) result[py::str(name)] = value;
  for (const auto& [name, value] : md.floats) result[py::str(name)] = double(value);
  for (const auto& [name, value] : md.ints) result[py::str(name)] = value;
  return result;
}

// Waits for the run with the GIL released, polling for Ctrl-C and reporting progress. A
// KeyboardInterrupt, or an exception from the progress callback, stops the run between tile
// passes and is raised once the run has returned.
RenderRun wait_for_run(std::future<RenderRun>& run, std::atomic<bool>& stop, const std::atomic<double>& fraction,
                       const py::object& progress) {
  double reported = -1;
  for (;;) {
    std::future_status status;
    {
      const py::gil_scoped_release release;
      status = run.wait_for(std::chrono::milliseconds(50));
    }
    if (status == std::future_status::ready) break;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      const double f = fraction.load();
      if (!progress.is_none() && f != reported) progress(reported = f);
    } catch (...) {
      stop.store(true);
      {
        const py::gil_scoped_release release;
        run.wait();
      }
      throw;  // the Python error; the run's own result or error is dropped
    }
  }
  RenderRun result = run.get();  // rethrows the run's error (InputError: ValueError)
  if (!progress.is_none() && reported != 1.0) progress(1.0);
  return result;
}

py::object render(const py::object& scene, const py::object& lens, const py::object& film_mm, const py::object& focus_m,
                  const py::object& spp, const py::object& resolution, const py::object& progress, const py::kwargs& options) {
  std::vector<std::string> arguments;
  add_argument(arguments, "lens", lens);
  add_argument(arguments, "film", film_mm);
  add_argument(arguments, "focus", focus_m);
  add_argument(arguments, "spp", spp);
  if (!resolution.is_none()) arguments.push_back("--resolution=" + resolution_text(resolution));
  for (const auto& [key, value] : options) add_argument(arguments, key.cast<std::string>(), value);
  if (!progress.is_none() && !PyCallable_Check(progress.ptr())) throw py::value_error("progress: must be callable");
  const std::string scene_text = argument_text("scene", scene);
  if (scene_text.starts_with("-")) arguments.push_back("--");  // still the positional scene
  arguments.push_back(scene_text);
  const RenderOptions parsed = parse_render_arguments(arguments);

  std::atomic<bool> stop{false};
  std::atomic<double> fraction{0};
  std::vector<RenderedImage> images;
  RenderRunHooks hooks;
  hooks.stop = &stop;
  hooks.progress = [&fraction](double f) { fraction.store(f); };
  hooks.rendered = [&images](const RenderPlan& plan, const PlannedImage& image, const RenderState& state,
                             const ImageStats&) {
    RenderedImage& out = images.emplace_back(RenderedImage{state.film.develop(), state.film.develop_aovs(),
                                                           make_image_metadata(plan, image)});
    add_render_metadata(out.metadata, state.stats, state.min_tile_samples(), state.max_tile_samples(), !state.complete());
  };
  // Image files only with output=, as the CLI writes them; --stats, --dump-rays, shards and
  // checkpoints whenever their options are given.
  hooks.image_files = parsed.output.empty() ? ImageFiles::NotWritten : ImageFiles::Written;
  const auto start = std::chrono::steady_clock::now();
  std::future<RenderRun> run = std::async(std::launch::async, [&] {
    try {
      return run_render(parsed, start, hooks);
    } catch (...) {
      remove_registered_temporaries();  // as main does on a failure
      throw;
    }
  });
  const RenderRun result = wait_for_run(run, stop, fraction, progress);

  const py::object stats = from_json(result.stats_json);
  py::list results;
  for (const RenderedImage& image : images) {
    py::dict info;
    info["metadata"] = metadata_dict(image.metadata);
    info["stats"] = stats;
    results.append(py::make_tuple(image_array(image.image), aov_arrays(image.aovs), info));
  }
  if (result.plan.series()) return results;
  return results[0];
}

}  // namespace

void add_render(py::module_& m) {
  using namespace py::literals;
  m.def("render", &render, "scene"_a, "lens"_a = py::none(), "film_mm"_a = py::none(), "focus_m"_a = py::none(),
        "spp"_a = py::none(), "resolution"_a = py::none(), "progress"_a = py::none(),
        "Renders a scene as `lensrender render` does and returns (image, aovs, info): the image as float32 H x W x 3 "
        "(film irradiance per unit scene radiance; radiance for pinhole and thin lens), the --aov channels as a dict of "
        "float32 H x W arrays by EXR channel name, and info = {'metadata': the EXR's lensrender:* attributes, 'stats': "
        "the --stats document}. A series (a list or start:stop:count of film_mm, focus_m, aperture, fstop, blades...) "
        "returns a list of them. Keyword arguments are the command's options with underscores (film_diag=43.27, "
        "camera_model='pinhole', aov='Z,N', look_from=(0, 1, 5), two_sided_emitters=True), parsed and checked by the CLI's "
        "option code: its errors are ValueError with its text. Writes image files only with output=. progress(fraction) "
        "is called on the calling thread while the render runs without the GIL; Ctrl-C stops it between passes and "
        "raises KeyboardInterrupt.");
}

}  // namespace lr::python
