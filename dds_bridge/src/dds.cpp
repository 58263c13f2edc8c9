#include "vgrasp/dds_bridge/dds.hpp"

namespace vgrasp::dds_bridge {

Entity::Entity(dds_entity_t handle, const std::string& what) : handle_(handle) {
  if (handle < 0) {
    handle_ = 0;
    throw std::runtime_error("DDS: " + what + ": " + dds_strretcode(handle));
  }
}

Entity& Entity::operator=(Entity&& o) noexcept {
  if (this != &o) {
    reset();
    handle_ = o.handle_;
    o.handle_ = 0;
  }
  return *this;
}

void Entity::reset() {
  if (handle_ > 0) dds_delete(handle_);
  handle_ = 0;
}

QosProfile sensor_qos(std::int64_t lease_ns, std::int64_t deadline_ns) {
  QosProfile p;
  p.liveliness_lease_ns = lease_ns;
  p.deadline_ns = deadline_ns;
  return p;
}

QosProfile latched_qos() {
  QosProfile p;
  p.reliable = true;
  p.transient_local = true;
  return p;
}

QosProfile command_qos() {
  QosProfile p;
  p.reliable = true;
  p.depth = 10;
  return p;
}

void fill_qos(const QosProfile& p, dds_qos_t* qos) {
  dds_qset_reliability(qos, p.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_MSECS(100));
  dds_qset_durability(qos, p.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, p.depth);
  if (p.liveliness_lease_ns > 0) dds_qset_liveliness(qos, DDS_LIVELINESS_MANUAL_BY_TOPIC, p.liveliness_lease_ns);
  if (p.deadline_ns > 0) dds_qset_deadline(qos, p.deadline_ns);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos, 1, &xcdr1);
}

Entity make_participant(int domain_id, const std::string& config) {
  if (!config.empty()) {
    // The domain entity lives until the last participant on it is deleted.
    const dds_entity_t domain = dds_create_domain(static_cast<dds_domainid_t>(domain_id), config.c_str());
    if (domain < 0 && domain != DDS_RETCODE_PRECONDITION_NOT_MET)  // already created in this process: reuse it
      throw std::runtime_error("DDS: domain " + std::to_string(domain_id) + " with the given configuration: " +
                               dds_strretcode(domain));
  }
  return Entity(dds_create_participant(static_cast<dds_domainid_t>(domain_id), nullptr, nullptr),
                "participant on domain " + std::to_string(domain_id));
}

void check(dds_return_t rc, const std::string& what) {
  if (rc < 0) throw std::runtime_error("DDS: " + what + ": " + dds_strretcode(rc));
}

}  // namespace vgrasp::dds_bridge
