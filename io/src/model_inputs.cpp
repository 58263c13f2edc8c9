#include "vgrasp/io/model_inputs.hpp"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "vgrasp/io/image_header.hpp"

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
                                                   const std::map<std::string, std::string>& files,
                                                   const ImageLimits& limits) {
  if (script.views.size() > limits.max_views)
    throw LimitExceeded("the operator script has " + std::to_string(script.views.size()) + " views, more than the limit of " +
                        std::to_string(limits.max_views));
  // Every distinct file the views name, checked from its header before anything is decoded.
  std::map<std::string, ImageHeader> headers;
  std::map<std::string, std::string> unusable;  // name -> why (fails only its views)
  std::uint64_t total = 0;
  for (const auto& view : script.views)
    for (const std::string& name : view.image) {
      auto it = files.find(name);
      if (it == files.end() || headers.count(name) || unusable.count(name)) continue;
      std::string why;
      const auto h = read_image_header(it->second, &why);
      if (!h) {
        unusable[name] = name + ": not a decodable image (" + why + "; PNG and JPEG are accepted)";
        continue;
      }
      if (headers.size() + 1 > limits.max_images)
        throw LimitExceeded("the request names more than " + std::to_string(limits.max_images) + " distinct images");
      if (h->pixels() > limits.max_image_pixels)
        throw LimitExceeded(name + ": " + h->format + " of " + std::to_string(h->width) + "x" + std::to_string(h->height) +
                            " pixels, more than the limit of " + std::to_string(limits.max_image_pixels) +
                            " pixels per image");
      total += h->pixels();
      if (total > limits.max_total_pixels)
        throw LimitExceeded("the request's images decode to more than " + std::to_string(limits.max_total_pixels) +
                            " bytes together (at " + name + ")");
      headers[name] = *h;
    }
  std::map<std::string, cv::Mat> decoded;
  for (const auto& [name, h] : headers) {
    const std::string& bytes = files.at(name);
    const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
    cv::Mat img;
    try {
      img = cv::imdecode(raw, cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception&) {
      img.release();
    }
    if (img.empty())
      unusable[name] = name + ": not a decodable image";
    else if (static_cast<std::uint32_t>(img.cols) != h.width || static_cast<std::uint32_t>(img.rows) != h.height)
      unusable[name] = name + ": decodes to " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                       ", not the size its header states";
    else
      decoded[name] = img;
  }
  std::vector<stereo::ViewImages> out(script.views.size());
  for (size_t k = 0; k < script.views.size(); ++k)
    for (int i = 0; i < 2; ++i) {
      const std::string& name = script.views[k].image[i];
      if (auto d = decoded.find(name); d != decoded.end())
        out[k].image[i] = d->second;  // shared, not copied
      else if (auto u = unusable.find(name); u != unusable.end())
        out[k].missing_reason[i] = u->second;
      else
        out[k].missing_reason[i] = name + ": not included in the request";
    }
  return out;
}

}  // namespace vgrasp::io
