#include "vgrasp/stereo/operator_script.hpp"

#include <set>

namespace vgrasp::stereo {
namespace {

struct TypeName {
  PrimitiveType type;
  const char* name;
};
constexpr TypeName kTypes[] = {
    {PrimitiveType::kCuboid, "cuboid"},   {PrimitiveType::kSphere, "sphere"},
    {PrimitiveType::kCylinder, "cylinder"}, {PrimitiveType::kCone, "cone"},
    {PrimitiveType::kPyramid, "pyramid"}, {PrimitiveType::kTable, "table"},
    {PrimitiveType::kRectangle, "rectangle"}, {PrimitiveType::kPoints, "points"},
};

struct OpName {
  EdgeOperator op;
  const char* name;
};
constexpr OpName kOps[] = {
    {EdgeOperator::kRoberts, "roberts"},     {EdgeOperator::kSobel, "sobel"},
    {EdgeOperator::kLaplacian, "laplacian"}, {EdgeOperator::kKirsch, "kirsch"},
    {EdgeOperator::kThreshold, "threshold"},
};

}  // namespace

const char* to_string(PrimitiveType t) {
  for (const auto& e : kTypes)
    if (e.type == t) return e.name;
  return "?";
}

std::optional<PrimitiveType> primitive_type_from_string(const std::string& s) {
  for (const auto& e : kTypes)
    if (s == e.name) return e.type;
  if (s == "wall" || s == "door" || s == "window") return PrimitiveType::kRectangle;
  return std::nullopt;
}

const char* to_string(EdgeOperator op) {
  for (const auto& e : kOps)
    if (e.op == op) return e.name;
  return "?";
}

std::optional<EdgeOperator> edge_operator_from_string(const std::string& s) {
  for (const auto& e : kOps)
    if (s == e.name) return e.op;
  return std::nullopt;
}

std::string check_object_shape(const ObjectSpec& o) {
  const std::string who = std::string(to_string(o.type)) + " '" + o.name + "': ";
  const size_t nv = o.vertices.size(), ne = o.ellipses.size();
  auto expect = [&](size_t v, size_t e, bool v_at_least, const char* what) -> std::string {
    const bool v_ok = v_at_least ? nv >= v : nv == v;
    if (!v_ok || ne != e)
      return who + "expected " + (v_at_least ? "at least " : "") + std::to_string(v) +
             " vertices and " + std::to_string(e) + " ellipses (" + what + "), found " +
             std::to_string(nv) + " and " + std::to_string(ne);
    return {};
  };
  std::string r;
  switch (o.type) {
    case PrimitiveType::kCuboid: r = expect(4, 0, false, "vertices 1, 2, 3, 6"); break;
    case PrimitiveType::kSphere: r = expect(0, 1, false, "the outline"); break;
    case PrimitiveType::kCylinder: r = expect(0, 2, false, "the two end circles"); break;
    case PrimitiveType::kCone: r = expect(1, 1, false, "apex; base circle"); break;
    case PrimitiveType::kPyramid: r = expect(4, 0, true, "base vertices then the apex"); break;
    case PrimitiveType::kTable: r = expect(8, 0, false, "top 1, 2, 3, 6 then leg 1, 2, 3, 6"); break;
    case PrimitiveType::kRectangle: r = expect(4, 0, false, "corners in order"); break;
    case PrimitiveType::kPoints: r = expect(1, 0, true, "named points"); break;
  }
  if (!r.empty()) return r;
  std::set<std::string> names;
  for (const auto& v : o.vertices) {
    if (!names.insert(v.name).second) return who + "vertex name '" + v.name + "' used twice";
    for (int i = 0; i < 2; ++i)
      if (v.rects[i].size() < 2)
        return who + "vertex '" + v.name + "': expected at least 2 rectangles (edges) in the " +
               (i ? "right" : "left") + " image, found " + std::to_string(v.rects[i].size());
  }
  return {};
}

}  // namespace vgrasp::stereo
