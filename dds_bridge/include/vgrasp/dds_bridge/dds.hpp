#pragma once
// Thin C++ ownership of Cyclone DDS entities and the QoS profiles a ROS 2 user expects.
#include <cstdint>
#include <stdexcept>
#include <string>

#include <dds/dds.h>

namespace vgrasp::dds_bridge {

/// Owns one dds_entity_t (participant, topic, reader, writer); deleted with its children.
class Entity {
 public:
  Entity() = default;
  /// Takes `handle`; throws std::runtime_error naming `what` when it is a DDS error.
  Entity(dds_entity_t handle, const std::string& what);
  ~Entity() { reset(); }
  Entity(Entity&& o) noexcept : handle_(o.handle_) { o.handle_ = 0; }
  Entity& operator=(Entity&& o) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  dds_entity_t get() const { return handle_; }
  explicit operator bool() const { return handle_ > 0; }
  void reset();

 private:
  dds_entity_t handle_ = 0;
};

/// Owns a dds_qos_t.
class Qos {
 public:
  Qos() : qos_(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(qos_); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  dds_qos_t* get() const { return qos_; }

 private:
  dds_qos_t* qos_;
};

/// What a topic's readers and writers use.
struct QosProfile {
  bool reliable = false;
  bool transient_local = false;
  int depth = 1;
  /// > 0: liveliness MANUAL_BY_TOPIC with this lease (the writer asserts it per upstream
  /// message), so subscribers learn that the source died; 0: AUTOMATIC.
  std::int64_t liveliness_lease_ns = 0;
  /// > 0: deadline offered (writer) or requested (reader).
  std::int64_t deadline_ns = 0;
};
/// Sensor data as ROS 2 publishes it: best effort, keep last 1, volatile.
QosProfile sensor_qos(std::int64_t lease_ns, std::int64_t deadline_ns);
/// Latched (camera info): reliable, transient local, keep last 1.
QosProfile latched_qos();
/// Commands and their results: reliable, keep last 10, volatile.
QosProfile command_qos();
/// The QoS with XCDR1 (the data representation ROS 2's rmw_cyclonedds uses).
void fill_qos(const QosProfile& p, dds_qos_t* qos);

/// A participant on `domain_id`; `config` (Cyclone XML, or file://PATH) configures the
/// domain first when not empty (else CYCLONEDDS_URI or Cyclone's defaults apply).
Entity make_participant(int domain_id, const std::string& config);

/// Throws std::runtime_error "DDS: <what>: <dds_strretcode(rc)>" when rc < 0.
void check(dds_return_t rc, const std::string& what);

}  // namespace vgrasp::dds_bridge
