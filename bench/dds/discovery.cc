// Discovery with many participants on loopback: simple discovery (Sextant's built-in settings:
// multicast on lo plus the 127.0.0.1 peer) against a Fast DDS Discovery Server
// (fast-discovery-server, every participant a CLIENT, multicast off). Each participant is a
// process of its own, as sextantd and `sextant echo` are, with one writer and one reader of a
// common topic (mesh: everyone matches everyone, the server's worst case), or as a fleet of
// sextantd and one `sextant echo` (fleet: each robot's topics its own, one monitor reading every
// robot's pose). Reported per run: the time from the first participant's start
// to the last one done (and from the last one's start: 50 processes starting on a loaded
// machine take seconds by themselves), and the discovery traffic on lo in that time: the UDP
// datagrams (and their IP bytes, headers included) sent to the domain's RTPS ports
// 7400+250*domain..+249 or to the server's port, counted by an AF_PACKET socket on lo (each
// datagram once: the outgoing copies are skipped). Other DDS users on lo run on other domains and
// are not counted. Then the steady traffic per second over a few seconds after all are done.
//
//   bench_discovery [--participants 50] [--runs 3] [--topology mesh|fleet|both] [--domain 226]
//                   [--steady-s 5] [--json OUT]
//
// Needs CAP_NET_RAW (root) for the packet socket and /usr/bin/fast-discovery-server (Debian's
// fastdds-tools). Domains: --domain for simple discovery, --domain + 1 with the server (226..231
// are the bench's).
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "sextant/testing/loopback.h"

#include "discovery_qos.h"  // lib/dds/src
#include "qos.h"            // lib/dds/src
#include "sextantPubSubTypes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

// ---- a participant (the child process) -------------------------------------------------------

struct Matches : fdds::DataWriterListener, fdds::DataReaderListener {
  std::atomic<int> readers{0}, writers{0};
  void on_publication_matched(fdds::DataWriter*,
                              const fdds::PublicationMatchedStatus& status) override {
    readers += status.current_count_change;
  }
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& status) override {
    writers += status.current_count_change;
  }
};

// Prints "done CREATED_NS DONE_NS" (steady clock: participant made, all it should match
// matched), or "timeout"; then waits for stdin to close and leaves. mesh: one writer and one
// reader of a common topic, matched with all `count` participants' (its own included). fleet:
// participant 0 is a monitor with a reader of every robot's rt/robot<i>/pose (as `sextant echo`
// following each camera), the others are robots (as sextantd) with a writer of their own pose
// topic and a reader of their own rt/robot<i>/initialpose; a robot is done when the monitor's
// reader matched, the monitor when all count-1 robots' writers did.
int RunParticipant(int domain, const std::string& servers, int count, int index, bool fleet,
                   double timeout_s) {
  fdds::DomainParticipantQos qos = sextant::dds::internal::ParticipantQos(
      domain, "", false, fmt::format("bench/discovery/{}", index));
  sextant::dds::internal::ApplyDiscovery(sextant::dds::ChooseDiscovery(servers, "--servers"), true,
                                         &qos);
  fdds::DomainParticipant* participant = sextant::dds::internal::CreateParticipant(domain, qos);
  const std::int64_t created = NowNs();
  fdds::TypeSupport type(new geometry_msgs::msg::dds_::PoseStamped_PubSubType());
  type.register_type(participant);
  const auto topic = [&](const std::string& name) {
    return participant->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  };
  Matches matches;
  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos writer_qos;
  writer_qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  const fdds::DataReaderQos reader_qos = sextant::dds::internal::PoseReaderQos(true, 1);
  int want_readers = count, want_writers = count;
  if (!fleet) {
    fdds::Topic* common = topic("rt/bench/discovery");
    publisher->create_datawriter(common, writer_qos, &matches);
    subscriber->create_datareader(common, reader_qos, &matches);
  } else if (index == 0) {
    for (int i = 1; i < count; ++i) {
      subscriber->create_datareader(topic(fmt::format("rt/robot{}/pose", i)), reader_qos, &matches);
    }
    want_readers = 0;
    want_writers = count - 1;
  } else {
    publisher->create_datawriter(topic(fmt::format("rt/robot{}/pose", index)), writer_qos,
                                 &matches);
    subscriber->create_datareader(topic(fmt::format("rt/robot{}/initialpose", index)), reader_qos,
                                  &matches);
    want_readers = 1;
    want_writers = 0;
  }
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (matches.readers < want_readers || matches.writers < want_writers) {
    if (Clock::now() > deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (matches.readers >= want_readers && matches.writers >= want_writers) {
    std::printf("done %lld %lld\n", static_cast<long long>(created),
                static_cast<long long>(NowNs()));
  } else {
    std::printf("timeout %d %d\n", matches.readers.load(), matches.writers.load());
  }
  std::fflush(stdout);
  char byte;
  while (read(0, &byte, 1) > 0) {
  }
  sextant::dds::internal::DeleteParticipant(participant);
  return 0;
}

// ---- the counter on lo -----------------------------------------------------------------------

struct Traffic {
  std::atomic<std::uint64_t> packets{0}, bytes{0}, multicast_packets{0};
};

// Counts into the Traffic it is pointed at (none: counts nothing).
class LoopbackCounter {
 public:
  LoopbackCounter(int domain, int server_port)
      : capture_(domain, server_port, [this](const sextant::testing::Datagram& d) {
          Traffic* traffic = current_.load();
          if (traffic == nullptr) return;
          ++traffic->packets;
          traffic->bytes += d.ip_bytes;
          if ((d.destination >> 28) == 0xE) ++traffic->multicast_packets;
        }) {
    if (!capture_.open()) {
      throw std::runtime_error("AF_PACKET socket on lo (needs CAP_NET_RAW): " +
                               std::string(std::strerror(capture_.error())));
    }
  }
  Traffic* current() { return current_.load(); }
  void CountInto(Traffic* traffic) { current_ = traffic; }

 private:
  std::atomic<Traffic*> current_{nullptr};
  sextant::testing::LoopbackCapture capture_;  // last: stops before current_ goes
};

// ---- the runs --------------------------------------------------------------------------------

struct Child {
  pid_t pid = -1;
  int out = -1;  // its stdout
  int in = -1;   // its stdin; closing it ends the child
};

Child Spawn(const std::vector<std::string>& args) {
  int out[2], in[2];
  if (pipe(out) != 0 || pipe(in) != 0) throw std::runtime_error("pipe");
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out[1], 1);
    dup2(in[0], 0);
    close(out[0]);
    close(in[1]);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(out[1]);
  close(in[0]);
  return Child{pid, out[0], in[1]};
}

// One line of the child's stdout (blocking, up to timeout_s).
std::string ReadLine(int fd, double timeout_s) {
  std::string line;
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    char c;
    if (read(fd, &c, 1) != 1) break;
    if (c == '\n') return line;
    line += c;
  }
  return line;
}

struct Result {
  std::string mode;
  int run = 0;
  int done = 0;  // participants that matched everyone
  double all_matched_s = -1;
  double median_matched_s = -1;
  double after_last_start_s = -1;  // from the last participant made to all matched
  std::uint64_t packets = 0, bytes = 0, multicast_packets = 0;
  double steady_packets_per_s = 0, steady_bytes_per_s = 0;
};

Result RunOnce(const std::string& self, bool with_server, bool fleet, int domain, int participants,
               double steady_s, int run) {
  Result result;
  result.mode = fmt::format("{}, {}", fleet ? "fleet" : "mesh",
                            with_server ? "discovery server" : "simple (multicast)");
  result.run = run;
  int port = 0;
  Child server;
  std::string servers;
  if (with_server) {
    port = sextant::testing::FreeLoopbackPort(SOCK_DGRAM);
    server = Spawn({"/usr/bin/fast-discovery-server", "-i", "0", "-l", "127.0.0.1", "-p",
                    std::to_string(port)});
    for (int i = 0; i < 50; ++i) {
      if (ReadLine(server.out, 5).find("Server is running") != std::string::npos) break;
    }
    servers = fmt::format("127.0.0.1:{}", port);
  }
  LoopbackCounter counter(domain, port);
  Traffic discovery, steady;
  counter.CountInto(&discovery);
  const std::int64_t start = NowNs();
  std::vector<Child> children;
  for (int i = 0; i < participants; ++i) {
    std::vector<std::string> args = {self,       "--child",
                                     "--domain", std::to_string(domain),
                                     "--count",  std::to_string(participants),
                                     "--index",  std::to_string(i)};
    if (fleet) args.push_back("--fleet");
    if (with_server) {
      args.push_back("--servers");
      args.push_back(servers);
    }
    children.push_back(Spawn(args));
  }
  std::vector<double> done_s;
  std::int64_t last_created = start;
  for (Child& c : children) {
    const std::string line = ReadLine(c.out, 120);
    if (line.rfind("done ", 0) == 0) {
      std::istringstream fields(line.substr(5));
      long long created = 0, done = 0;
      fields >> created >> done;
      last_created = std::max<std::int64_t>(last_created, created);
      done_s.push_back(static_cast<double>(done - start) * 1e-9);
    } else {
      std::fprintf(stderr, "participant %d: '%s'\n", static_cast<int>(&c - children.data()),
                   line.c_str());
    }
  }
  counter.CountInto(&steady);
  result.packets = discovery.packets;
  result.bytes = discovery.bytes;
  result.multicast_packets = discovery.multicast_packets;
  result.done = static_cast<int>(done_s.size());
  if (!done_s.empty()) {
    std::sort(done_s.begin(), done_s.end());
    result.all_matched_s = done_s.back();
    result.median_matched_s = done_s[done_s.size() / 2];
    result.after_last_start_s =
        result.all_matched_s - static_cast<double>(last_created - start) * 1e-9;
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(steady_s));
  counter.CountInto(nullptr);
  result.steady_packets_per_s = static_cast<double>(steady.packets) / steady_s;
  result.steady_bytes_per_s = static_cast<double>(steady.bytes) / steady_s;
  for (Child& c : children) close(c.in);
  for (Child& c : children) {
    int status = 0;
    waitpid(c.pid, &status, 0);
    close(c.out);
  }
  if (with_server) {
    kill(server.pid, SIGKILL);
    waitpid(server.pid, nullptr, 0);
    close(server.out);
    close(server.in);
  }
  return result;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Discovery of many participants on loopback: simple against Discovery Server"};
  int participants = 50, runs = 3, domain = 226, count = 0, index = 0;
  double steady_s = 5, timeout_s = 60;
  bool child = false, fleet = false;
  std::string topology = "both";
  std::string json, servers;
  app.add_option("--participants", participants, "participants (processes)");
  app.add_option("--runs", runs, "runs of each mode");
  app.add_option("--domain", domain, "domain of simple discovery; +1 with the server");
  app.add_option("--steady-s", steady_s, "seconds of steady traffic measured after discovery");
  app.add_option("--json", json, "write the results here");
  app.add_option("--topology", topology, "mesh, fleet or both")
      ->check(CLI::IsMember({"mesh", "fleet", "both"}));
  app.add_flag("--fleet", fleet)->group("");
  app.add_flag("--child", child)->group("");
  app.add_option("--count", count)->group("");
  app.add_option("--index", index)->group("");
  app.add_option("--servers", servers)->group("");
  app.add_option("--timeout-s", timeout_s)->group("");
  CLI11_PARSE(app, argc, argv);
  if (child) return RunParticipant(domain, servers, count, index, fleet, timeout_s);

  signal(SIGPIPE, SIG_IGN);
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::vector<Result> results;
  std::vector<bool> topologies;
  if (topology != "fleet") topologies.push_back(false);
  if (topology != "mesh") topologies.push_back(true);
  for (int run = 0; run < runs; ++run) {
    for (const bool with_fleet : topologies) {
      for (const bool with_server : {false, true}) {
        results.push_back(RunOnce(self, with_server, with_fleet, domain + (with_server ? 1 : 0),
                                  participants, steady_s, run));
        const Result& r = results.back();
        std::fprintf(stderr, "run %d %s: %d/%d done, %.3f s\n", run, r.mode.c_str(), r.done,
                     participants, r.all_matched_s);
      }
    }
  }
  std::printf("%d participant processes on lo (Fast DDS 2.9.1)\n", participants);
  std::printf(
      "| topology, discovery | run | matched | all matched (s) | median (s) | last start to all "
      "matched (s) | packets | bytes | of them multicast | steady packets/s | steady bytes/s |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n");
  nlohmann::json out = nlohmann::json::array();
  for (const Result& r : results) {
    std::printf("| %s | %d | %d/%d | %.3f | %.3f | %.3f | %llu | %llu | %llu | %.0f | %.0f |\n",
                r.mode.c_str(), r.run, r.done, participants, r.all_matched_s, r.median_matched_s,
                r.after_last_start_s, static_cast<unsigned long long>(r.packets),
                static_cast<unsigned long long>(r.bytes),
                static_cast<unsigned long long>(r.multicast_packets), r.steady_packets_per_s,
                r.steady_bytes_per_s);
    out.push_back({{"mode", r.mode},
                   {"run", r.run},
                   {"participants", participants},
                   {"matched", r.done},
                   {"all_matched_s", r.all_matched_s},
                   {"median_matched_s", r.median_matched_s},
                   {"after_last_start_s", r.after_last_start_s},
                   {"packets", r.packets},
                   {"bytes", r.bytes},
                   {"multicast_packets", r.multicast_packets},
                   {"steady_packets_per_s", r.steady_packets_per_s},
                   {"steady_bytes_per_s", r.steady_bytes_per_s}});
  }
  if (!json.empty()) std::ofstream(json) << out.dump(2) << "\n";
  return 0;
}
