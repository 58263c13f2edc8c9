// The ROS 2 interface package (dds_bridge/vgrasp_msgs/msg/*.msg, what a ROS 2 user builds)
// and the DDS IDL the bridge is compiled from (dds_bridge/idl/vgrasp_msgs.idl) describe
// the same types: every message's fields in the same order with the same types, mapped
// as rosidl maps them (float64 -> double, bool -> boolean, T[] -> sequence<T>,
// pkg/Type -> pkg::msg::dds_::Type_). A field added to one and not the other fails here.
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;
const fs::path kRoot = "dds_bridge";  // tests run in the source tree

using Fields = std::vector<std::pair<std::string, std::string>>;  // (type, name)

std::string idl_type(std::string t) {
  std::string seq;
  if (t.size() > 2 && t.substr(t.size() - 2) == "[]") {
    t = t.substr(0, t.size() - 2);
    seq = "sequence";
  }
  static const std::map<std::string, std::string> prim = {
      {"float64", "double"}, {"float32", "float"}, {"bool", "boolean"}, {"string", "string"},
      {"uint8", "uint8"},    {"uint32", "uint32"}, {"uint64", "uint64"}, {"int32", "int32"}, {"int64", "int64"}};
  std::string out;
  if (const auto it = prim.find(t); it != prim.end()) out = it->second;
  else if (const auto slash = t.find('/'); slash != std::string::npos)
    out = t.substr(0, slash) + "::msg::dds_::" + t.substr(slash + 1) + "_";
  else
    out = "vgrasp_msgs::msg::dds_::" + t + "_";
  return seq.empty() ? out : "sequence<" + out + ">";
}

Fields msg_fields(const fs::path& file) {
  std::ifstream in(file);
  Fields out;
  for (std::string line; std::getline(in, line);) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream ss(line);
    std::string type, name;
    if (!(ss >> type >> name)) continue;
    if (name.find('=') != std::string::npos || line.find('=') != std::string::npos) continue;  // a constant
    out.emplace_back(idl_type(type), name);
  }
  return out;
}

std::map<std::string, Fields> idl_structs(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  std::string s = std::regex_replace(text.str(), std::regex("//[^\n]*"), "");
  std::map<std::string, Fields> out;
  const std::regex st(R"(struct\s+(\w+)_\s*\{([^}]*)\})");
  const std::regex member(R"(^\s*([\w:<>]+)\s+(\w+)\s*;)");
  for (auto it = std::sregex_iterator(s.begin(), s.end(), st); it != std::sregex_iterator(); ++it) {
    Fields f;
    std::istringstream body((*it)[2].str());
    for (std::string line; std::getline(body, line);) {
      std::smatch m;
      if (std::regex_search(line, m, member)) f.emplace_back(m[1].str(), m[2].str());
    }
    out[(*it)[1].str()] = f;
  }
  return out;
}

TEST(VgraspMsgs, EveryMsgFileMatchesItsIdlStruct) {
  const auto idl = idl_structs(kRoot / "idl" / "vgrasp_msgs.idl");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(kRoot / "vgrasp_msgs" / "msg")) {
    if (entry.path().extension() != ".msg") continue;
    ++files;
    const std::string name = entry.path().stem().string();
    SCOPED_TRACE(name);
    const auto it = idl.find(name);
    ASSERT_NE(it, idl.end()) << "no struct " << name << "_ in vgrasp_msgs.idl";
    EXPECT_EQ(msg_fields(entry.path()), it->second);
  }
  EXPECT_EQ(files, 7);
  EXPECT_EQ(idl.size(), 7u) << "a struct in vgrasp_msgs.idl without its .msg file";
  // The CMakeLists of the interface package lists every .msg file.
  std::ifstream cm(kRoot / "vgrasp_msgs" / "CMakeLists.txt");
  std::stringstream t;
  t << cm.rdbuf();
  for (const auto& [name, fields] : idl) EXPECT_NE(t.str().find("msg/" + name + ".msg"), std::string::npos) << name;
}

}  // namespace
