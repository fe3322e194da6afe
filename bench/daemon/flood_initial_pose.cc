// Floods rt/initialpose from a process of its own, as a rogue or broken node on the robot's
// network would: bench_flood runs it beside sextantd.
//
//   flood_initial_pose --domain D --kind bad|valid [--rate HZ] [--seconds S]
//                      [--pose X Y Z QX QY QZ QW] [--frame map]
//
// bad: cycles through every kind sextantd refuses (NaN, a quaternion of norm 2, a negative
// variance, another frame, 1 km outside the map, stamped 1 h ahead). valid: the given pose
// (stamped now, RViz's covariance), moved by up to 1 cm each time so no two are equal. Prints
// "ready" once a reader matched, then "sent N in S s" at the end.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <time.h>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <limits>
#include <thread>
#include <vector>

#include "convert.h"  // lib/dds/src: the stamps as the publisher writes them
#include "qos.h"      // lib/dds/src
#include "sextant/core/clock.h"
#include "sextant/dds/topics.h"
#include "sextantPubSubTypes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
using Message = geometry_msgs::msg::dds_::PoseWithCovarianceStamped_;

// The i-th sample: a valid pose near `pose`, or the (i mod 6)-th bad kind.
void Fill(bool valid, std::uint64_t i, const std::vector<double>& pose, const std::string& frame,
          Message* m) {
  m->header().frame_id(frame);
  sextant::dds::internal::ToWire(sextant::RealtimeNs(), &m->header().stamp());
  auto& p = m->pose().pose();
  const double wiggle = 0.01 * static_cast<double>(i % 100) / 100.0;
  p.position().x(pose[0] + wiggle);
  p.position().y(pose[1]);
  p.position().z(pose[2]);
  p.orientation().x(pose[3]);
  p.orientation().y(pose[4]);
  p.orientation().z(pose[5]);
  p.orientation().w(pose[6]);
  auto& c = m->pose().covariance();
  c.fill(0);
  c[0] = c[7] = 0.25;
  c[35] = 0.068;
  if (valid) return;
  switch (i % 6) {
    case 0:
      p.position().x(std::numeric_limits<double>::quiet_NaN());
      break;
    case 1:
      p.orientation().w(2.0);
      break;
    case 2:
      c[7] = -1.0;
      break;
    case 3:
      m->header().frame_id("odom");
      break;
    case 4:
      p.position().x(1000.0);
      break;
    default:
      sextant::dds::internal::ToWire(sextant::RealtimeNs() + 3600'000'000'000,
                                     &m->header().stamp());
      break;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Floods rt/initialpose"};
  int domain = 216;
  std::string kind = "bad";
  double rate = 1000;
  double seconds = 10;
  std::vector<double> pose = {0, 0, 0, 0, 0, 0, 1};
  std::string frame = "map";
  app.add_option("--domain", domain, "DDS domain")->required();
  app.add_option("--kind", kind, "bad or valid")->check(CLI::IsMember({"bad", "valid"}));
  app.add_option("--rate", rate, "samples per second")->check(CLI::PositiveNumber);
  app.add_option("--seconds", seconds, "how long")->check(CLI::PositiveNumber);
  app.add_option("--pose", pose, "x y z qx qy qz qw of the valid poses")->expected(7);
  app.add_option("--frame", frame, "frame_id of the valid poses");
  CLI11_PARSE(app, argc, argv);

  namespace internal = sextant::dds::internal;
  fdds::DomainParticipant* participant = internal::CreateParticipant(
      domain, internal::ParticipantQos(domain, {}, false, "flood_initial_pose"));
  fdds::TypeSupport type(new geometry_msgs::msg::dds_::PoseWithCovarianceStamped_PubSubType());
  type.register_type(participant);
  fdds::Topic* topic = participant->create_topic(std::string(sextant::dds::kInitialPoseTopic),
                                                 type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;  // RViz's: reliable, keep last 1
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 1;
  fdds::DataWriter* writer = publisher->create_datawriter(topic, qos);
  if (writer == nullptr) {
    std::fprintf(stderr, "cannot create the writer\n");
    return 1;
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (true) {
    fdds::PublicationMatchedStatus status;
    writer->get_publication_matched_status(status);
    if (status.current_count > 0) break;
    if (std::chrono::steady_clock::now() > deadline) {
      std::fprintf(stderr, "no reader of rt/initialpose\n");
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::printf("ready\n");
  std::fflush(stdout);

  const bool valid = kind == "valid";
  const auto period_ns = static_cast<std::int64_t>(1e9 / rate);
  const std::int64_t start = sextant::MonotonicNs();
  const auto total = static_cast<std::uint64_t>(rate * seconds);
  Message m;
  std::uint64_t sent = 0;
  for (std::uint64_t i = 0; i < total; ++i) {
    const std::int64_t at = start + static_cast<std::int64_t>(i) * period_ns;
    const timespec wake{static_cast<time_t>(at / 1'000'000'000),
                        static_cast<long>(at % 1'000'000'000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, nullptr);
    Fill(valid, i, pose, frame, &m);
    if (writer->write(&m)) ++sent;
  }
  const double elapsed = static_cast<double>(sextant::MonotonicNs() - start) * 1e-9;
  std::printf("sent %llu in %.3f s\n", static_cast<unsigned long long>(sent), elapsed);
  std::fflush(stdout);
  internal::DeleteParticipant(participant);
  return 0;
}
