#pragma once
// Synthetic renderer with exact ground truth, for tests, benchmarks and the simulator.
//
// Scene (frame O = marker frame of marker_types.hpp, metres): a white box whose front
// face is the plane z_O = 0 with the marker square centred at O; the box stands on a
// table (top at the box's bottom face), with a floor 0.75 m lower and a wall behind;
// optional clutter (non-red objects, and red objects smaller than the target) placed
// behind the box's face plane so it never occludes the marker; optional extra quads
// (occluders) given in O. Rendering is exact ray casting per pixel through the inverse
// Brown model (rays precomputed once per camera at the pixel-corner grid; the ray–quad
// tests in single precision, 4 rays per SIMD step, ~1e-5 px); pixels whose
// four corners see different surfaces/texels get N² samples on a rank-1 lattice (rays
// bilinearly interpolated, < 1e-4 px error; edge quantisation 1/N² px), i.e. area-weighted anti-aliasing. Then exposure and
// white-balance gains, optional Gaussian blur (sigma px) and linear motion blur, additive Gaussian noise (sigma
// grey levels, seeded), rounding to 8 bits.
//
// Pixel convention (OpenCV): the centre of pixel (i, j) is at u = i, v = j; pixel (i, j)
// covers [i-0.5, i+0.5] × [j-0.5, j+0.5]. Ground-truth corners are the distorted pixel
// projections of the marker corners (labels 1..4 at indices 0..3), exact to ~1e-9 px.
// Throws std::invalid_argument on an invalid camera or scene parameter (values printed).

#include <array>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/vision/camera_model.hpp"

namespace vgrasp::vision {

/// A planar parallelogram p0 + a·ea + b·eb, a, b ∈ [0, 1], in the scene's frame.
/// `texture` (optional, CV_8U) is stretched over it: 0 = `dark_bgr`, 255 = `bgr`.
/// `checker_a`/`checker_b` > 0 draws a checkerboard of that many cells instead.
struct SceneQuad {
  Vec3 p0 = Vec3::Zero(), ea = Vec3::UnitX(), eb = Vec3::UnitY();
  Vec3 bgr{200, 200, 200};       ///< 0..255, before shading
  Vec3 dark_bgr{25, 25, 25};     ///< texture value 0 / dark checker cells
  cv::Mat texture;               ///< CV_8UC1, row 0 at b = 0, column 0 at a = 0
  int checker_a = 0, checker_b = 0;
  bool shaded = true;            ///< Lambert shading with the scene light
  bool one_sided = false;        ///< visible only from the side ea × eb points to
};

/// A plain, shaded, two-sided quad p0 + a·ea + b·eb of colour `bgr`.
SceneQuad scene_quad(const Vec3& p0, const Vec3& ea, const Vec3& eb, const Vec3& bgr);

struct RenderOptions {
  double noise_sigma = 0;        ///< additive Gaussian noise, grey levels
  double blur_sigma_px = 0;      ///< Gaussian blur (optics), pixels; 0 = none
  double motion_blur_px = 0;     ///< linear motion blur, length in pixels (0..64); 0 = none
  double motion_blur_angle_deg = 0;  ///< its direction in the image, from +u towards +v
  double exposure_gain = 1;      ///< multiplies every channel
  Vec3 white_balance_bgr{1, 1, 1};
  int supersample = 8;           ///< N×N samples in edge pixels (1..16)
  std::uint64_t seed = 1;        ///< noise seed
  /// Noise from one precomputed N(0, 1) field per workspace read at a seeded offset (each
  /// frame's noise is a shifted copy of the same field): about 10x cheaper, for the
  /// simulator. Off: an independent field per seed.
  bool fast_noise = false;
};

struct MarkerScene {
  Pose X_CO = Pose::Identity();
  double marker_side_m = 0.10;
  Vec3 marker_bgr{40, 35, 190};
  /// Optional texture (AprilTag/ArUco pattern, CV_8UC1) drawn instead of the red square,
  /// covering a square of side `texture_side_m` centred at O; GT corners stay at ±side/2.
  cv::Mat texture;
  double texture_side_m = 0;
  Vec3 box_size_m{0.20, 0.22, 0.20};  ///< width (x_O), height (y_O), depth (-z_O)
  bool environment = true;           ///< table, floor, wall
  /// Table top (= the box's bottom face) above the floor. The table spans x_O in
  /// [-0.7, 0.7] and z_O in [-0.9, 0] (front edge flush with the marked face); the wall
  /// is the plane z_O = -1.5.
  double table_height_m = 0.75;
  /// The environment (table, floor, wall, clutter) in O: identity while the box stands on
  /// the table; the simulator sets it when the box is lifted or moved.
  Pose X_OE = Pose::Identity();
  bool clutter = true;               ///< non-red objects on the table and wall
  bool red_clutter = false;          ///< red objects smaller than the target
  std::uint64_t clutter_seed = 7;
  std::vector<SceneQuad> extra_quads_O;  ///< e.g. occluders in front of the marker
};

struct RenderResult {
  cv::Mat image;                     ///< CV_8UC3 BGR, camera width × height
  std::array<Vec2, 4> corners_px{};  ///< GT distorted pixel corners, labels 1..4
  Vec2 centre_px = Vec2::Zero();     ///< GT projection of O
  Pose X_CO = Pose::Identity();
  bool corners_in_image = false;     ///< all four corners inside [0, w-1] × [0, h-1]
};

struct ChessboardScene {
  Pose X_CB = Pose::Identity();  ///< board frame B: origin at inner corner (0,0), x along columns, y along rows
  int inner_cols = 9, inner_rows = 6;
  double square_m = 0.025;
  double margin_squares = 1.0;   ///< white margin around the board, in squares
};

struct ChessboardRender {
  cv::Mat image;                 ///< CV_8UC3
  std::vector<Vec2> corners_px;  ///< row-major (row j, column i), inner corner (i, j) at (i·s, j·s, 0) in B
  bool all_corners_in_image = false;
};

/// Caches the per-camera ray grid and frame buffers between renders (not thread-safe: one
/// workspace per thread; a render itself uses cv::parallel_for_).
struct RenderWorkspace {
  CameraIntrinsics cam;              ///< camera the ray grid was built for
  std::vector<float> ray_x, ray_y;   ///< (w+1)×(h+1) normalised rays at pixel corners, single precision, one array per coordinate (SIMD)
  std::vector<int> best_q;           ///< the nearest quad per corner ray (-1: background)
  std::vector<float> best_t;
  std::vector<float> best_a, best_b; ///< the nearest quad's (a, b) per corner ray
  cv::Mat accum, noise, noise_field;
  bool ready = false;
};

/// A view of the marker for test and benchmark sets: its centre at pixel (u, v) and
/// `dist_m` deep, facing the camera (R_CO = diag(1, −1, −1)) then tilted by `tilt_deg` about
/// the in-plane axis at `azimuth_deg`, and turned by `roll_deg` about the optical axis.
Pose marker_view_pose(const CameraIntrinsics& cam, double dist_m, double tilt_deg, double azimuth_deg,
                      double roll_deg, double u_px, double v_px);

/// Renders the marker scene at `scene.X_CO` through `cam`.
RenderResult render_marker_scene(const CameraIntrinsics& cam, const MarkerScene& scene,
                                 const RenderOptions& opt, RenderWorkspace& ws);

/// Renders a chessboard (white margin) in front of a grey wall.
ChessboardRender render_chessboard(const CameraIntrinsics& cam, const ChessboardScene& scene,
                                   const RenderOptions& opt, RenderWorkspace& ws);

/// `n` views of the default board (ChessboardScene{}) as a user takes them for a
/// calibration: 0.45–0.75 m away, tilted up to 43° about a random in-plane axis, turned
/// up to 14°, spread over the image; only views with every inner corner inside are kept.
/// `opt.seed` is replaced per view from a generator seeded with `seed`. Throws
/// std::runtime_error when no pose fits the image after 50·n tries.
std::vector<cv::Mat> render_chessboard_views(const CameraIntrinsics& cam, int n, std::uint64_t seed,
                                             RenderOptions opt = {});

/// Renders arbitrary quads given in the camera frame (background colour `bg_bgr`).
cv::Mat render_quads_C(const CameraIntrinsics& cam, const std::vector<SceneQuad>& quads_C,
                       const Vec3& bg_bgr, const RenderOptions& opt, RenderWorkspace& ws);

}  // namespace vgrasp::vision
