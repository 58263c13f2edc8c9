#pragma once
// What the operator tells the modelling system (§2.2 of the paper): per view
// (one stereo pair), per object, the primitive type and, for each image, the
// rectangles in which to look for the object's edges, with the edge
// detector and threshold to use. Pure data; the YAML form is read and
// written by vgrasp::io (operator_script_yaml.hpp), whose header documents
// the file format.
//
// Every object is described generically by the image features it needs:
//   * vertices: each the intersection of ≥ 2 straight edges, one rectangle
//     per edge in each image (the left and right images may list different
//     edges: an edge hidden in one view is simply not listed there);
//   * ellipses: each an outline or circle seen as an ellipse, one rectangle
//     per image.
// The type says how many of each it takes and how they are used:
//   cuboid     4 vertices: 1, 2, 3, 6 of the convention in primitives.hpp
//   sphere     1 ellipse: the outline
//   cylinder   2 ellipses: the end circles
//   cone       1 ellipse (the base circle) + 1 vertex (the apex)
//   pyramid    ≥ 3 base vertices in order around the base, then the apex
//   table      8 vertices: the top's 1, 2, 3, 6 then one leg's 1, 2, 3, 6
//   rectangle  4 corners in order around it (wall, door, window: `label`)
//   points     ≥ 1 vertices (named points, e.g. for part mating)

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/stereo/edge_features.hpp"

namespace vgrasp::stereo {

enum class PrimitiveType { kCuboid, kSphere, kCylinder, kCone, kPyramid, kTable, kRectangle, kPoints };
const char* to_string(PrimitiveType t);
std::optional<PrimitiveType> primitive_type_from_string(const std::string& s);
const char* to_string(EdgeOperator op);
std::optional<EdgeOperator> edge_operator_from_string(const std::string& s);

/// One operator rectangle, optionally overriding the object's detector.
struct RectSpec {
  cv::Rect rect;
  std::optional<EdgeOperator> op;
  std::optional<double> threshold;
};

struct VertexSpec {
  std::string name;                    ///< e.g. "1", "apex"; unique within the object
  std::vector<RectSpec> rects[2];      ///< [0] left image, [1] right image; ≥ 2 each
};

struct EllipseSpec {
  std::string name;  ///< e.g. "outline", "end1"
  RectSpec rect[2];  ///< left, right
};

struct ObjectSpec {
  std::string name;  ///< unique per view; the same name in two views = the same object
  PrimitiveType type = PrimitiveType::kCuboid;
  std::string label;   ///< free text (e.g. "door" for a rectangle)
  std::string view;    ///< name of the view it is measured in
  EdgeOptions edges;   ///< detector and threshold for its rectangles
  std::vector<VertexSpec> vertices;
  std::vector<EllipseSpec> ellipses;
};

struct ViewSpec {
  std::string name;
  std::string image[2];  ///< left, right image file names (relative to the script)
};

/// Part mating (§4.2.4): two `points` objects of three points each, part 1
/// (the peg face, 1 2 3) and part 2 (the opening, 4 5 6).
struct MatingSpec {
  std::string name;
  std::string part1, part2;
  double margin_m = 0;
};

/// Precision measure 2 of §3: a known size to compare a measured dimension
/// with (`dimension`: a key of the primitive's dimensions, e.g. "length",
/// "radius", or "a-b" for the distance between two named points).
struct KnownSize {
  std::string object, dimension;
  double value_m = 0;
};

enum class RegistrationChoice { kCayley, kSvd };

struct OperatorScript {
  std::string scene = "scene";
  std::string calibration;  ///< calibration file name (relative to the script)
  std::vector<ViewSpec> views;
  std::vector<ObjectSpec> objects;
  std::vector<MatingSpec> mating;
  std::vector<KnownSize> known_sizes;
  RegistrationChoice registration = RegistrationChoice::kCayley;
};

/// How many vertices / ellipses `type` needs: exact, or a minimum when
/// `at_least` is true. Empty string when `object` has them, else what is
/// missing ("cuboid 'box': expected 4 vertices (1, 2, 3, 6), found 3").
std::string check_object_shape(const ObjectSpec& object);

}  // namespace vgrasp::stereo
