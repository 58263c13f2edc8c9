#include "vgrasp/io/operator_script_yaml.hpp"

#include <fstream>
#include <set>
#include <sstream>

#include "yaml_reader.hpp"

namespace vgrasp::io {
namespace {

using namespace vgrasp::stereo;

constexpr const char* kFormat = "vgrasp.operator_script/1";

std::string idx(const std::string& key, size_t i) { return key + "[" + std::to_string(i) + "]"; }

struct ScriptReader : detail::YamlReader {
  int integer(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(key, "expected an integer, got " + describe(n));
    try {
      return n.as<int>();
    } catch (const YAML::Exception&) {
      fail(key, "expected an integer, got " + describe(n));
    }
  }

  EdgeOperator detector(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(key, "expected a detector name, got " + describe(n));
    const auto op = edge_operator_from_string(n.Scalar());
    if (!op) fail(key, "unknown detector " + describe(n) + " (expected roberts, sobel, laplacian, kirsch or threshold)");
    return *op;
  }

  double threshold(const YAML::Node& map, const std::string& key) const {
    const double t = number(map, key, "threshold");
    if (!(t > 0 && t <= 1e4)) fail(key + ".threshold", "expected a number in (0, 10000], got " + std::to_string(t));
    return t;
  }

  cv::Rect rect_list(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() != 4) fail(key, "expected [x, y, w, h], got " + describe(n));
    int v[4];
    for (size_t i = 0; i < 4; ++i) v[i] = integer(n[i], idx(key, i));
    if (v[2] <= 0 || v[3] <= 0) fail(key, "expected [x, y, w, h] with w, h > 0");
    if (std::abs(v[0]) > 100000 || std::abs(v[1]) > 100000 || v[2] > 100000 || v[3] > 100000)
      fail(key, "expected coordinates within ±100000 pixels");
    return {v[0], v[1], v[2], v[3]};
  }

  RectSpec rect(const YAML::Node& n, const std::string& key) const {
    RectSpec r;
    if (n.IsSequence()) {
      r.rect = rect_list(n, key);
      return r;
    }
    if (!n.IsMap()) fail(key, "expected [x, y, w, h] or {rect: [x, y, w, h], detector, threshold}, got " + describe(n));
    only_keys(n, key, {"rect", "detector", "threshold"});
    r.rect = rect_list(child(n, key, "rect"), key + ".rect");
    if (n["detector"]) r.op = detector(n["detector"], key + ".detector");
    if (n["threshold"]) r.threshold = threshold(n, key);
    return r;
  }

  std::string name(const YAML::Node& map, const std::string& key, const char* field = "name") const {
    const std::string s = text(map, key, field);
    if (s.empty() || s.size() > 200) fail(key + "." + field, "expected 1 to 200 characters");
    return s;
  }
};

std::vector<std::string> default_vertex_names(PrimitiveType t, size_t n) {
  std::vector<std::string> v;
  if (t == PrimitiveType::kCuboid) v = {"1", "2", "3", "6"};
  if (t == PrimitiveType::kTable) v = {"top 1", "top 2", "top 3", "top 6", "leg 1", "leg 2", "leg 3", "leg 6"};
  if (t == PrimitiveType::kCone) v = {"apex"};
  for (size_t i = v.size(); i < n; ++i) v.push_back(std::to_string(i + 1));
  if (t == PrimitiveType::kPyramid && n > 0) v[n - 1] = "apex";
  return v;
}

std::vector<std::string> default_ellipse_names(PrimitiveType t, size_t n) {
  std::vector<std::string> v;
  if (t == PrimitiveType::kSphere) v = {"outline"};
  if (t == PrimitiveType::kCylinder) v = {"end1", "end2"};
  if (t == PrimitiveType::kCone) v = {"base"};
  for (size_t i = v.size(); i < n; ++i) v.push_back("ellipse " + std::to_string(i + 1));
  return v;
}

OperatorScript read_script(const YAML::Node& root, const ScriptReader& r) {
  if (!root.IsMap()) r.fail("(top level)", "expected a map, got " + ScriptReader::describe(root));
  r.only_keys(root, "", {"format", "scene", "calibration", "registration", "defaults", "views", "objects", "mating", "known_sizes"});
  OperatorScript s;
  const std::string fmt = r.text(root, "", "format");
  if (fmt != kFormat) r.fail("format", "expected \"" + std::string(kFormat) + "\", got '" + fmt + "'");
  if (root["scene"]) s.scene = r.name(root, "", "scene");
  s.calibration = r.name(root, "", "calibration");
  if (root["registration"]) {
    const std::string m = r.text(root, "", "registration");
    if (m == "cayley") s.registration = RegistrationChoice::kCayley;
    else if (m == "svd") s.registration = RegistrationChoice::kSvd;
    else r.fail("registration", "expected cayley or svd, got '" + m + "'");
  }
  EdgeOptions defaults{EdgeOperator::kSobel, 15.0, true};
  if (root["defaults"]) {
    const YAML::Node d = root["defaults"];
    if (!d.IsMap()) r.fail("defaults", "expected a map, got " + ScriptReader::describe(d));
    r.only_keys(d, "defaults", {"detector", "threshold"});
    if (d["detector"]) defaults.op = r.detector(d["detector"], "defaults.detector");
    if (d["threshold"]) defaults.threshold = r.threshold(d, "defaults");
  }
  const YAML::Node views = r.child(root, "", "views");
  if (!views.IsSequence() || views.size() == 0) r.fail("views", "expected a non-empty list of views");
  std::set<std::string> view_names;
  for (size_t i = 0; i < views.size(); ++i) {
    const std::string key = idx("views", i);
    r.only_keys(views[i], key, {"name", "left", "right"});
    ViewSpec v;
    v.name = r.name(views[i], key);
    v.image[0] = r.name(views[i], key, "left");
    v.image[1] = r.name(views[i], key, "right");
    if (!view_names.insert(v.name).second) r.fail(key + ".name", "view '" + v.name + "' listed twice");
    s.views.push_back(v);
  }
  const YAML::Node objects = r.child(root, "", "objects");
  if (!objects.IsSequence()) r.fail("objects", "expected a list, got " + ScriptReader::describe(objects));
  std::set<std::pair<std::string, std::string>> seen;  // (view, name)
  for (size_t i = 0; i < objects.size(); ++i) {
    const std::string key = idx("objects", i);
    const YAML::Node o = objects[i];
    r.only_keys(o, key, {"name", "type", "label", "view", "detector", "threshold", "vertices", "ellipses"});
    ObjectSpec spec;
    spec.name = r.name(o, key);
    const std::string type = r.text(o, key, "type");
    const auto t = primitive_type_from_string(type);
    if (!t) r.fail(key + ".type", "unknown type '" + type + "' (expected cuboid, sphere, cylinder, cone, pyramid, table, rectangle, wall, door, window or points)");
    spec.type = *t;
    spec.label = o["label"] ? r.text(o, key, "label") : (spec.type == PrimitiveType::kRectangle && type != "rectangle" ? type : "");
    spec.view = o["view"] ? r.name(o, key, "view") : s.views.front().name;
    if (!view_names.count(spec.view)) r.fail(key + ".view", "no view named '" + spec.view + "'");
    if (!seen.insert({spec.view, spec.name}).second)
      r.fail(key + ".name", "object '" + spec.name + "' listed twice in view '" + spec.view + "'");
    spec.edges = defaults;
    if (o["detector"]) spec.edges.op = r.detector(o["detector"], key + ".detector");
    if (o["threshold"]) spec.edges.threshold = r.threshold(o, key);
    if (o["vertices"]) {
      const YAML::Node vs = o["vertices"];
      if (!vs.IsSequence()) r.fail(key + ".vertices", "expected a list, got " + ScriptReader::describe(vs));
      const auto names = default_vertex_names(spec.type, vs.size());
      for (size_t j = 0; j < vs.size(); ++j) {
        const std::string vk = key + "." + idx("vertices", j);
        r.only_keys(vs[j], vk, {"name", "left", "right"});
        VertexSpec v;
        v.name = vs[j]["name"] ? r.name(vs[j], vk) : names[j];
        for (int side = 0; side < 2; ++side) {
          const char* sname = side ? "right" : "left";
          const YAML::Node list = r.child(vs[j], vk, sname);
          const std::string lk = vk + "." + sname;
          if (!list.IsSequence() || list.size() < 2 || list.size() > 16 || (list.size() == 4 && list[0].IsScalar()))
            r.fail(lk, "expected a list of 2 to 16 rectangles (one per edge through the vertex), got " + ScriptReader::describe(list));
          for (size_t k = 0; k < list.size(); ++k) v.rects[side].push_back(r.rect(list[k], idx(lk, k)));
        }
        spec.vertices.push_back(std::move(v));
      }
    }
    if (o["ellipses"]) {
      const YAML::Node es = o["ellipses"];
      if (!es.IsSequence()) r.fail(key + ".ellipses", "expected a list, got " + ScriptReader::describe(es));
      const auto names = default_ellipse_names(spec.type, es.size());
      for (size_t j = 0; j < es.size(); ++j) {
        const std::string ek = key + "." + idx("ellipses", j);
        r.only_keys(es[j], ek, {"name", "left", "right"});
        EllipseSpec e;
        e.name = es[j]["name"] ? r.name(es[j], ek) : names[j];
        e.rect[0] = r.rect(r.child(es[j], ek, "left"), ek + ".left");
        e.rect[1] = r.rect(r.child(es[j], ek, "right"), ek + ".right");
        spec.ellipses.push_back(std::move(e));
      }
    }
    if (const std::string shape = check_object_shape(spec); !shape.empty()) r.fail(key, shape);
    s.objects.push_back(std::move(spec));
  }
  if (const YAML::Node m = root["mating"]) {
    if (!m.IsSequence()) r.fail("mating", "expected a list");
    for (size_t i = 0; i < m.size(); ++i) {
      const std::string key = idx("mating", i);
      r.only_keys(m[i], key, {"name", "part1", "part2", "margin_m"});
      MatingSpec ms;
      ms.name = m[i]["name"] ? r.name(m[i], key) : "mating " + std::to_string(i + 1);
      ms.part1 = r.name(m[i], key, "part1");
      ms.part2 = r.name(m[i], key, "part2");
      if (m[i]["margin_m"]) ms.margin_m = r.number(m[i], key, "margin_m");
      s.mating.push_back(ms);
    }
  }
  if (const YAML::Node k = root["known_sizes"]) {
    if (!k.IsSequence()) r.fail("known_sizes", "expected a list");
    for (size_t i = 0; i < k.size(); ++i) {
      const std::string key = idx("known_sizes", i);
      r.only_keys(k[i], key, {"object", "dimension", "value_m"});
      KnownSize ks{r.name(k[i], key, "object"), r.name(k[i], key, "dimension"), r.number(k[i], key, "value_m")};
      if (!(ks.value_m > 0)) r.fail(key + ".value_m", "expected a positive length in metres");
      s.known_sizes.push_back(ks);
    }
  }
  return s;
}

void emit_rect(YAML::Emitter& e, const RectSpec& r, const EdgeOptions& object) {
  const bool plain = (!r.op || *r.op == object.op) && (!r.threshold || *r.threshold == object.threshold);
  if (!plain) e << YAML::Flow << YAML::BeginMap << YAML::Key << "rect";
  e << YAML::Flow << YAML::BeginSeq << r.rect.x << r.rect.y << r.rect.width << r.rect.height << YAML::EndSeq;
  if (!plain) {
    if (r.op) e << YAML::Key << "detector" << YAML::Value << to_string(*r.op);
    if (r.threshold) e << YAML::Key << "threshold" << YAML::Value << *r.threshold;
    e << YAML::EndMap;
  }
}

}  // namespace

OperatorScript parse_operator_script(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(name + ": not valid YAML (" + e.what() + ")");
  }
  try {
    return read_script(root, ScriptReader{{name}});
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(name + ": malformed operator script (" + e.what() + ")");
  }
}

OperatorScript load_operator_script(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot be read");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_operator_script(ss.str(), path);
}

std::string operator_script_to_yaml(const OperatorScript& s) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << kFormat;
  e << YAML::Key << "scene" << YAML::Value << s.scene;
  e << YAML::Key << "calibration" << YAML::Value << s.calibration;
  e << YAML::Key << "registration" << YAML::Value << (s.registration == RegistrationChoice::kCayley ? "cayley" : "svd");
  e << YAML::Key << "views" << YAML::Value << YAML::BeginSeq;
  for (const ViewSpec& v : s.views)
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << v.name << YAML::Key << "left"
      << YAML::Value << v.image[0] << YAML::Key << "right" << YAML::Value << v.image[1] << YAML::EndMap;
  e << YAML::EndSeq;
  e << YAML::Key << "objects" << YAML::Value << YAML::BeginSeq;
  for (const ObjectSpec& o : s.objects) {
    e << YAML::BeginMap;
    e << YAML::Key << "name" << YAML::Value << o.name;
    e << YAML::Key << "type" << YAML::Value << to_string(o.type);
    if (!o.label.empty()) e << YAML::Key << "label" << YAML::Value << o.label;
    e << YAML::Key << "view" << YAML::Value << o.view;
    e << YAML::Key << "detector" << YAML::Value << to_string(o.edges.op);
    e << YAML::Key << "threshold" << YAML::Value << o.edges.threshold;
    if (!o.vertices.empty()) {
      e << YAML::Key << "vertices" << YAML::Value << YAML::BeginSeq;
      for (const VertexSpec& v : o.vertices) {
        e << YAML::BeginMap << YAML::Key << "name" << YAML::Value << v.name;
        for (int side = 0; side < 2; ++side) {
          e << YAML::Key << (side ? "right" : "left") << YAML::Value << YAML::Flow << YAML::BeginSeq;
          for (const RectSpec& r : v.rects[side]) emit_rect(e, r, o.edges);
          e << YAML::EndSeq;
        }
        e << YAML::EndMap;
      }
      e << YAML::EndSeq;
    }
    if (!o.ellipses.empty()) {
      e << YAML::Key << "ellipses" << YAML::Value << YAML::BeginSeq;
      for (const EllipseSpec& el : o.ellipses) {
        e << YAML::BeginMap << YAML::Key << "name" << YAML::Value << el.name;
        for (int side = 0; side < 2; ++side) {
          e << YAML::Key << (side ? "right" : "left") << YAML::Value;
          emit_rect(e, el.rect[side], o.edges);
        }
        e << YAML::EndMap;
      }
      e << YAML::EndSeq;
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  if (!s.mating.empty()) {
    e << YAML::Key << "mating" << YAML::Value << YAML::BeginSeq;
    for (const MatingSpec& m : s.mating)
      e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << m.name << YAML::Key << "part1"
        << YAML::Value << m.part1 << YAML::Key << "part2" << YAML::Value << m.part2 << YAML::Key << "margin_m"
        << YAML::Value << m.margin_m << YAML::EndMap;
    e << YAML::EndSeq;
  }
  if (!s.known_sizes.empty()) {
    e << YAML::Key << "known_sizes" << YAML::Value << YAML::BeginSeq;
    for (const KnownSize& k : s.known_sizes)
      e << YAML::Flow << YAML::BeginMap << YAML::Key << "object" << YAML::Value << k.object << YAML::Key
        << "dimension" << YAML::Value << k.dimension << YAML::Key << "value_m" << YAML::Value << k.value_m
        << YAML::EndMap;
    e << YAML::EndSeq;
  }
  e << YAML::EndMap;
  return std::string("# vgrasp operator script (see io/include/vgrasp/io/operator_script_yaml.hpp)\n") + e.c_str() + "\n";
}

void save_operator_script(const std::string& path, const OperatorScript& s) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot be written");
  f << operator_script_to_yaml(s);
  if (!f) throw std::runtime_error(path + ": write failed");
}

}  // namespace vgrasp::io
