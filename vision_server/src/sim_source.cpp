#include "vgrasp/vision_server/sim_source.hpp"

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

#include "vgrasp/io/log.hpp"
#include "vgrasp/net/client.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/proto/robot_convert.hpp"

namespace vgrasp::vision_server {

namespace {

constexpr std::size_t kMaxWaiting = 4;

class SimSource final : public FrameSource {
 public:
  SimSource(std::string spec, const net::Endpoint& endpoint, const SourceOptions& options)
      : spec_(std::move(spec)), work_(net::asio::make_work_guard(io_)) {
    const double connect_timeout_s = options.connect_timeout_s;
    net::ClientOptions co;
    co.server = endpoint;
    co.tls = options.sim_tls;
    co.tls_server_name = options.sim_tls_server_name;
    v1::Hello hello = net::make_hello(v1::ROLE_VISION_SERVER, "vision_server (sim source)");
    hello.set_auth_token(options.sim_auth_token);
    client_ = std::make_unique<net::ReconnectingClient>(
        io_, co, hello,
        net::ReconnectingClient::Handlers{{},
                                          [this](const net::Session::Ptr& s, const v1::Envelope& e, const std::string&) {
                                            handle(*s, e);
                                          },
                                          [this](const std::string& why) {
                                            log::warn("{}: disconnected ({}); reconnecting", spec_, why);
                                          },
                                          {}});
    client_->start();
    thread_ = std::thread([this] { io_.run(); });
    std::unique_lock lock(m_);
    if (!cv_.wait_for(lock, std::chrono::duration<double>(connect_timeout_s), [this] { return camera_.has_value(); })) {
      lock.unlock();
      shutdown();
      throw std::runtime_error("--source " + spec_ + ": no CameraInfo from the simulator within " +
                               std::to_string(connect_timeout_s) + " s (is robot_sim running there?)");
    }
  }
  ~SimSource() override { shutdown(); }

  std::optional<Frame> next() override {
    std::unique_lock lock(m_);
    cv_.wait(lock, [this] { return stopping_ || !frames_.empty(); });
    if (stopping_) return std::nullopt;
    Frame f = std::move(frames_.front());
    frames_.pop_front();
    return f;
  }
  std::optional<vision::CameraIntrinsics> own_calibration() const override {
    std::lock_guard lock(m_);
    return camera_;
  }
  std::string name() const override { return spec_; }
  void interrupt() override {
    std::lock_guard lock(m_);
    stopping_ = true;
    cv_.notify_all();
  }

 private:
  void shutdown() {
    interrupt();
    net::asio::post(io_, [this] { client_->stop(); });
    work_.reset();
    io_.stop();
    if (thread_.joinable()) thread_.join();
  }

  void handle(const net::Session& session, const v1::Envelope& e) {
    if (e.has_camera_info()) {
      const std::string problem = proto::validate(e.camera_info());
      if (!problem.empty()) {
        warnings_.warn("invalid CameraInfo", spec_ + ": CameraInfo dropped: " + problem);
        return;
      }
      std::lock_guard lock(m_);
      camera_ = proto::from_proto(e.camera_info());
      cv_.notify_all();
      return;
    }
    if (!e.has_sim_camera_frame()) return;
    const auto& f = e.sim_camera_frame();
    const std::string problem = proto::validate(f);
    if (!problem.empty()) {
      warnings_.warn("invalid SimCameraFrame", spec_ + ": SimCameraFrame dropped: " + problem);
      return;
    }
    Frame frame;
    frame.bgr.create(static_cast<int>(f.height_px()), static_cast<int>(f.width_px()), CV_8UC3);
    std::memcpy(frame.bgr.data, f.bgr8().data(), f.bgr8().size());
    // The simulator's clock mapped onto ours: every time this server publishes is on its
    // own clock, whatever machine the frame came from.
    const auto clock = session.clock();
    if (!clock && f.capture_time_ns() > 0)
      warnings_.warn("no clock offset", spec_ + ": no clock samples from the simulator yet; its capture times are "
                                                "taken as this machine's");
    frame.capture_time_ns = f.capture_time_ns() <= 0 ? net::wall_time_ns()
                            : clock               ? clock->to_local_ns(f.capture_time_ns())
                                                  : f.capture_time_ns();
    frame.source_time_s = f.sim_time_s();
    std::lock_guard lock(m_);
    if (frames_.size() >= kMaxWaiting) {
      frames_.pop_front();
      warnings_.warn("frame dropped", spec_ + ": the pipeline fell behind the simulator; dropping the oldest frame");
    }
    frames_.push_back(std::move(frame));
    cv_.notify_all();
  }

  std::string spec_;
  net::asio::io_context io_;
  net::asio::executor_work_guard<net::asio::io_context::executor_type> work_;
  std::unique_ptr<net::ReconnectingClient> client_;
  std::thread thread_;
  mutable std::mutex m_;
  std::condition_variable cv_;
  std::deque<Frame> frames_;
  std::optional<vision::CameraIntrinsics> camera_;
  bool stopping_ = false;
  log::CountedWarnings warnings_;
};

}  // namespace

std::unique_ptr<FrameSource> open_sim_source(const std::string& spec, const SourceOptions& options) {
  const net::Endpoint endpoint = net::parse_endpoint(spec.substr(6), "--source sim://");
  return std::make_unique<SimSource>(spec, endpoint, options);
}

}  // namespace vgrasp::vision_server
