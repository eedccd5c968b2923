// lensrender.Lens: a lens opened as the lens tools open it (app/lens_tool_options.h), its
// `lens info --json`, focusing, the 64-ray batch tracer and the exit pupil.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <optional>
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "app/lens_commands.h"
#include "app/lens_tool_options.h"
#include "lens_files/lens_json.h"
#include "optics/lens_analysis.h"
#include "optics/lens_system.h"
#include "pupils/exit_pupil.h"
#include "python/bindings.h"

namespace lr::python {
namespace {

// The prescription and the lens tools' options (film, stop) it is opened with; the lens is
// remade through make_tool_lens whenever they change, so every check is the tools'.
class Lens {
 public:
  Lens(LensPrescription prescription, LensToolOptions options)
      : m_prescription(std::move(prescription)),
        m_options(std::move(options)),
        m_lens(make_tool_lens(m_prescription, m_options, InfinityFocus::IfReal)) {}

  static Lens load(const std::string& name_or_path, const std::string& format) {
    LensToolOptions options;
    options.lens = name_or_path;
    options.format = format;
    return Lens(load_tool_prescription(options), options);
  }
  static Lens from_json(const std::string& text) {
    LensToolOptions options;
    options.lens = "<json>";
    options.format = "json";
    return Lens(parse_lens_json(text, options.lens), options);
  }

  const LensSystem& system() const { return m_lens; }
  const LensToolOptions& options() const { return m_options; }
  const LensPrescription& prescription() const { return m_prescription; }
  // 0 as in the tools: the film at infinity focus, the stop fully open.
  void set_film_mm(double film_mm) { reopen(&LensToolOptions::film_mm, finite("film_mm", film_mm)); }
  void set_aperture_mm(double aperture_mm) { reopen(&LensToolOptions::aperture_mm, finite("aperture_mm", aperture_mm)); }

  static double finite(const char* name, double v) {
    if (!std::isfinite(v)) throw py::value_error(std::string(name) + ": must be a finite number, got " + std::to_string(v));
    return v;
  }

 private:
  void reopen(double LensToolOptions::*field, double value) {
    LensToolOptions options = m_options;
    options.*field = value;
    m_lens = make_tool_lens(m_prescription, options, InfinityFocus::IfReal);
    m_options = options;
  }
  LensPrescription m_prescription;
  LensToolOptions m_options;
  LensSystem m_lens;
};

py::object info(const Lens& lens, double film_diag_mm, int field_rays) {
  return from_json(lens_info_json(lens.system(), lens.options(), film_diag_mm, field_rays));
}

// An (N, 3) float64 C-contiguous numpy array of finite values, else ValueError.
py::array_t<double> ray_array(const py::handle& object, const char* name) {
  const std::string want = std::string(name) + ": expected a C-contiguous numpy array of shape (N, 3) and dtype float64";
  if (!py::isinstance<py::array>(object)) throw py::value_error(want + ", got " + std::string(py::str(object.get_type())));
  const auto array = py::reinterpret_borrow<py::array>(object);
  if (!py::isinstance<py::array_t<double>>(array))
    throw py::value_error(want + ", got dtype " + std::string(py::str(array.dtype())));
  if (array.ndim() != 2 || array.shape(1) != 3)
    throw py::value_error(want + ", got shape " + std::string(py::str(py::getattr(array, "shape"))));
  if (!(array.flags() & py::array::c_style)) throw py::value_error(want + ", got a non-contiguous array (use numpy.ascontiguousarray)");
  const auto typed = py::reinterpret_borrow<py::array_t<double>>(array);
  const double* v = typed.data();
  for (py::ssize_t i = 0; i < 3 * typed.shape(0); ++i)
    if (!std::isfinite(v[i])) throw py::value_error(std::string(name) + ": row " + std::to_string(i / 3) + " is not finite");
  return typed;
}

// Through LensSystem::trace_from_film_batch, 64 rays at a time.
py::dict trace(const Lens& lens, const py::handle& points_object, const py::handle& directions_object,
               std::optional<double> wavelength_nm) {
  const py::array_t<double> points = ray_array(points_object, "points_mm");
  const py::array_t<double> directions = ray_array(directions_object, "directions");
  const py::ssize_t n = points.shape(0);
  if (directions.shape(0) != n)
    throw py::value_error("directions: " + std::to_string(directions.shape(0)) + " rows for " + std::to_string(n) + " points");
  const double* d = directions.data();
  for (py::ssize_t i = 0; i < n; ++i) {
    const double length = std::sqrt(d[3 * i] * d[3 * i] + d[3 * i + 1] * d[3 * i + 1] + d[3 * i + 2] * d[3 * i + 2]);
    if (!(std::abs(length - 1) <= 1e-9))
      throw py::value_error("directions: row " + std::to_string(i) + " does not have unit length (" + std::to_string(length) + ")");
  }
  const LensSystem& system = lens.system();
  // The batch's spectral indices hold over the visible range; the d line is traced with the
  // file's indices (a lens without dispersion has no others).
  const bool spectral = wavelength_nm && system.is_dispersive() && *wavelength_nm != kWavelengthD_nm;
  if (wavelength_nm && !(*wavelength_nm >= 380 && *wavelength_nm <= 780))
    throw py::value_error("wavelength_nm: must be from 380 to 780 nm, got " + std::to_string(*wavelength_nm));

  py::array_t<double> out_points({n, py::ssize_t(3)}), out_directions({n, py::ssize_t(3)}), transmission(n);
  py::array_t<bool> passed(n);
  py::array_t<int> surface(n);
  std::vector<RayFate> fates(static_cast<size_t>(n));
  {
    const py::gil_scoped_release release;
    const double* p = points.data();
    double *op = out_points.mutable_data(), *od = out_directions.mutable_data();
    LensRayBatch batch;
    batch.spectral = spectral;
    for (py::ssize_t first = 0; first < n; first += LensRayBatch::kCapacity) {
      batch.count = int(std::min<py::ssize_t>(LensRayBatch::kCapacity, n - first));
      for (int k = 0; k < batch.count; ++k) {
        const py::ssize_t i = 3 * (first + k);
        batch.set(k, {{p[i], p[i + 1], p[i + 2]}, {d[i], d[i + 1], d[i + 2]}});
        batch.wavelength_nm[k] = wavelength_nm.value_or(kWavelengthD_nm);
      }
      system.trace_from_film_batch(batch);
      for (int k = 0; k < batch.count; ++k) {
        const py::ssize_t i = first + k;
        const bool ok = batch.fate[k] == RayFate::Passed;
        const LensRay ray = batch.ray(k);
        const std::array<double, 6> values = {ray.origin.x, ray.origin.y, ray.origin.z,
                                              ray.direction.x, ray.direction.y, ray.direction.z};
        for (int c = 0; c < 3; ++c) {
          op[3 * i + c] = ok ? values[size_t(c)] : NAN;  // a dead ray has no outgoing ray
          od[3 * i + c] = ok ? values[size_t(c) + 3] : NAN;
        }
        fates[size_t(i)] = batch.fate[k];
        passed.mutable_data()[i] = ok;
        surface.mutable_data()[i] = batch.surface[k];
        transmission.mutable_data()[i] = batch.transmission[k];
      }
    }
  }
  py::list fate_names;
  for (const RayFate f : fates) fate_names.append(to_string(f));
  py::dict result;
  result["points_mm"] = out_points;
  result["directions"] = out_directions;
  result["passed"] = passed;
  result["fate"] = py::module_::import("numpy").attr("array")(fate_names, py::arg("dtype") = "U");
  result["surface"] = surface;
  result["transmission"] = transmission;
  return result;
}

// The exit-pupil tables and the field survey of `lens info` at one film radius.
py::dict exit_pupil(const Lens& lens, double film_radius_mm, double film_diag_mm, int rays) {
  const double half_diagonal_mm = 0.5 * Lens::finite("film_diag_mm", film_diag_mm);
  if (!(half_diagonal_mm > 0)) throw py::value_error("film_diag_mm: must be positive");
  if (!(film_radius_mm >= 0 && film_radius_mm <= half_diagonal_mm))
    throw py::value_error("film_radius_mm: must be from 0 to the film's half-diagonal " + std::to_string(half_diagonal_mm) +
                          " mm, got " + std::to_string(film_radius_mm));
  if (rays < 1) throw py::value_error("rays: must be positive, got " + std::to_string(rays));
  const LensSystem system = lens.system().at_wavelength(kWavelengthD_nm);  // as `lens info` surveys
  check_rear_rim_clears_film(system);
  std::optional<ExitPupilSampler> pupil;
  FieldSurvey survey;
  std::optional<ExitPupilSampler::Bounds> bounds;
  {
    const py::gil_scoped_release release;
    pupil.emplace(system, half_diagonal_mm);
    const double fractions[] = {0.0, film_radius_mm / half_diagonal_mm};  // the centre: relative illumination
    survey = compute_field_survey(system, *pupil, fractions, rays);
    bounds = pupil->sampled_bounds(film_radius_mm);
  }
  const FieldSurveyPoint& s = survey.points[1];
  py::dict result;
  result["film_radius_mm"] = film_radius_mm;
  result["rear_disk_radius_mm"] = rear_sampling_radius_mm(system, film_radius_mm);
  result["bounds_min_mm"] = bounds ? py::object(py::make_tuple(bounds->min_mm.x, bounds->min_mm.y)) : py::none();
  result["bounds_max_mm"] = bounds ? py::object(py::make_tuple(bounds->max_mm.x, bounds->max_mm.y)) : py::none();
  result["sampled_area_mm2"] = pupil->sampled_area_mm2(pupil->table_at(film_radius_mm));
  result["survival_rear"] = s.survival_rear;
  result["survival_pupil"] = s.survival_pupil;
  result["irradiance_sr"] = s.irradiance_sr;
  result["irradiance_std_error_sr"] = s.irradiance_std_error_sr;
  result["relative_illumination"] = s.relative_illumination;
  result["pupil_build_s"] = pupil->build_seconds();
  return result;
}

}  // namespace

void add_lens(py::module_& m) {
  using namespace py::literals;
  py::class_<Lens>(m, "Lens", "A lens prescription opened as `lensrender lens ...` opens it (film at infinity focus, stop fully open)")
      .def_static("load", &Lens::load, "name_or_path"_a, "format"_a = "auto",
                  "A lens file, or the name of a shipped lens (dgauss, wide.22mm, ...); format as --lens-format")
      .def_static("from_json", &Lens::from_json, "text"_a, "A lens from the text of a JSON lens file (lenses/FORMAT.md)")
      .def_property_readonly("name", [](const Lens& l) { return l.prescription().name; })
      .def_property_readonly("path", [](const Lens& l) { return l.prescription().path; })
      .def_property_readonly("efl_mm", [](const Lens& l) { return compute_paraxial_properties(l.system()).efl_mm; })
      .def_property_readonly("bfd_mm", [](const Lens& l) { return compute_paraxial_properties(l.system()).bfd_mm; })
      .def_property_readonly("f_number", [](const Lens& l) { return compute_paraxial_properties(l.system()).f_number; },
                             "Paraxial f-number at the current stop")
      .def_property_readonly("dispersive", [](const Lens& l) { return l.system().is_dispersive(); })
      .def_property_readonly("max_aperture_mm", [](const Lens& l) { return l.system().max_stop_diameter_mm(); })
      .def_property("film_mm", [](const Lens& l) { return l.system().film_distance_mm(); }, &Lens::set_film_mm,
                    "Film distance, rear vertex to film [mm], as --film; 0: infinity focus")
      .def_property("aperture_mm", [](const Lens& l) { return l.system().stop_diameter_mm(); }, &Lens::set_aperture_mm,
                    "Stop diameter [mm], as --aperture; 0: fully open")
      .def_property_readonly("surfaces", [](const Lens& l) { return py::object(info(l, 43.27, 0)["surfaces"]); },
                             "The surfaces, front to back, as `lens info --json` lists them")
      .def("info", &info, "film_diag_mm"_a = 43.27, "field_rays"_a = 100000,
           "The dict `lensrender lens info --json` prints for this lens (film and stop as set)")
      .def("film_for_focus",
           [](const Lens& l, double distance_m) {
             if (std::isnan(distance_m)) throw py::value_error("distance_m: must be a number, got nan");
             return film_distance_for_focus(l.system(), distance_m);
           },
           "distance_m"_a, "Film distance [mm] that focuses at distance_m from the film plane (inf: infinity), by real rays")
      .def("trace", &trace, "points_mm"_a, "directions"_a, "wavelength_nm"_a = py::none(),
           "Traces rays from the film through the lens (64-ray batch tracer). points_mm, directions: (N, 3) float64, lens "
           "frame (film at z = 0, +z toward the scene), unit directions. Returns a dict: points_mm, directions (the rays "
           "leaving the front element, NaN for dead rays), passed (bool), fate (str), surface (file index where a ray died, "
           "-1) and transmission (the iris mask). wavelength_nm: None for the d line (587.56 nm), else 380-780 nm")
      .def("exit_pupil", &exit_pupil, "film_radius_mm"_a, "film_diag_mm"_a = 43.27, "rays"_a = 100000,
           "The exit-pupil tables at a film radius: the box sampled on the rear-vertex plane (bounds_min_mm, "
           "bounds_max_mm), its area, the rear-element disk, and the survival of rear-element and pupil sampling with "
           "`lens info`'s field survey");
  m.attr("D_LINE_NM") = kWavelengthD_nm;
}

}  // namespace lr::python
