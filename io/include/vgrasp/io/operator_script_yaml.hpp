#pragma once
// Operator scripts (YAML) for the modelling tool: what the operator marked,
// so a session can be replayed and edited. Format:
//
//   format: vgrasp.operator_script/1
//   scene: desk                          # name
//   calibration: stereo_calibration.yaml # relative to the script's folder
//   registration: cayley                 # or svd (multi-view)
//   defaults: {detector: sobel, threshold: 15}
//   views:
//     - {name: front, left: front_left.png, right: front_right.png}
//   objects:
//     - name: box                        # same name in two views = same object
//       type: cuboid                     # cuboid sphere cylinder cone pyramid table
//                                        # rectangle (wall door window) points
//       view: front                      # default: the first view
//       detector: kirsch                 # roberts sobel laplacian kirsch threshold
//       threshold: 20                    # optional overrides of the defaults
//       vertices:                        # each: ≥ 2 rectangles [x, y, w, h] per image,
//         - name: "1"                    #   one around each edge through the vertex
//           left:  [[120, 80, 30, 12], [100, 95, 12, 30]]
//           right: [[130, 82, 30, 12], {rect: [111, 96, 12, 30], detector: roberts}]
//       ellipses:                        # each: one rectangle per image around the outline
//         - {name: outline, left: [300, 200, 60, 60], right: [280, 198, 62, 60]}
//   mating:                              # part mating (§4.2.4): two 3-point objects
//     - {name: insert, part1: peg, part2: hole, margin_m: 0.0}
//   known_sizes:                         # precision measure 2 (§3)
//     - {object: box, dimension: length, value_m: 0.030}
//
// What each type needs is in vgrasp/stereo/operator_script.hpp. Vertex and
// ellipse names default to the type's convention (cuboid 1 2 3 6, cylinder
// end1 end2, ...). Every field is checked on load: errors are
// std::runtime_error "SOURCE: objects[2].vertices[0].left[1]: expected
// [x, y, w, h] with w, h > 0".
#include <string>

#include "vgrasp/stereo/operator_script.hpp"

namespace vgrasp::io {

stereo::OperatorScript load_operator_script(const std::string& path);
stereo::OperatorScript parse_operator_script(const std::string& yaml_text, const std::string& name);

/// YAML text that parse_operator_script reads back to the same script.
std::string operator_script_to_yaml(const stereo::OperatorScript& script);
void save_operator_script(const std::string& path, const stereo::OperatorScript& script);

}  // namespace vgrasp::io
