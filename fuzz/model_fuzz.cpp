// libFuzzer target: the modelling tool's inputs. The first byte picks what the
// rest is: an operator script (parsed; when it parses, every object is built
// on a rendered stereo pair, so arbitrary rectangles, names and types run the
// whole pipeline), or a stereo calibration file held in memory. Loaders must
// return something valid or throw std::runtime_error; the pipeline must never
// throw or crash on a script that loaded.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "vgrasp/io/operator_script_yaml.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"
#include "vgrasp/experiments/example_scene.hpp"

using namespace vgrasp;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const stereo::ExampleScene ex = [] {
    stereo::ExampleOptions o;
    o.two_views = false;
    return stereo::make_example_scene(o);
  }();
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] & 1) {
    try {
      const stereo::StereoRig rig = io::parse_stereo_calibration(text, "fuzz");
      if (!stereo::validate(rig).empty()) __builtin_trap();  // must never return an invalid rig
    } catch (const std::runtime_error&) {
    }
    return 0;
  }
  stereo::OperatorScript script;
  try {
    script = io::parse_operator_script(text, "fuzz");
  } catch (const std::runtime_error&) {
    return 0;
  }
  for (const auto& o : script.objects)
    if (!stereo::check_object_shape(o).empty()) __builtin_trap();  // loader let a bad shape through
  // Every view gets the example's images; the scene must come back, never throw.
  std::vector<stereo::ViewImages> images(script.views.size(), ex.images[0]);
  const stereo::Scene scene = stereo::build_scene(script, images, ex.rig);
  if (static_cast<std::size_t>(scene.objects_ok()) > scene.objects.size()) __builtin_trap();
  return 0;
}
