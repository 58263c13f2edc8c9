#pragma once
// `model interactive`: the operator marks rectangles on a stereo pair in an
// OpenCV window (needs a display), picks detector and threshold with keys,
// sees each fit at once, and saves the operator script.
#include <string>

namespace vgrasp::model_tool {

struct InteractiveOptions {
  std::string left, right;        ///< image files
  std::string calibration;        ///< stereo calibration file (for the live 3-D readout)
  std::string script_out;         ///< operator script to write
  std::string script_in;          ///< optional script to continue editing
};

/// Returns the process exit code (0 saved, 1 error, 3 no display).
int run_interactive(const InteractiveOptions& options);

}  // namespace vgrasp::model_tool
