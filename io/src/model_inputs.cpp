#include "vgrasp/io/model_inputs.hpp"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>

namespace vgrasp::io {

std::vector<stereo::ViewImages> load_view_images(const stereo::OperatorScript& script, const std::string& base_dir) {
  std::vector<stereo::ViewImages> out(script.views.size());
  for (size_t k = 0; k < script.views.size(); ++k)
    for (int i = 0; i < 2; ++i) {
      const std::filesystem::path p = std::filesystem::path(base_dir) / script.views[k].image[i];
      if (!std::filesystem::exists(p)) {
        out[k].missing_reason[i] = p.string() + ": file not found";
        continue;
      }
      out[k].image[i] = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
      if (out[k].image[i].empty()) out[k].missing_reason[i] = p.string() + ": not a readable image";
    }
  return out;
}

std::vector<stereo::ViewImages> decode_view_images(const stereo::OperatorScript& script,
                                                   const std::map<std::string, std::string>& files) {
  std::vector<stereo::ViewImages> out(script.views.size());
  for (size_t k = 0; k < script.views.size(); ++k)
    for (int i = 0; i < 2; ++i) {
      const std::string& name = script.views[k].image[i];
      auto it = files.find(name);
      if (it == files.end()) {
        out[k].missing_reason[i] = name + ": not included in the request";
        continue;
      }
      const cv::Mat bytes(1, static_cast<int>(it->second.size()), CV_8U, const_cast<char*>(it->second.data()));
      try {
        out[k].image[i] = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
      } catch (const cv::Exception&) {
        out[k].image[i].release();
      }
      if (out[k].image[i].empty()) out[k].missing_reason[i] = name + ": not a decodable image";
    }
  return out;
}

}  // namespace vgrasp::io
