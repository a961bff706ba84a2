// How many vehicles the cloud side sustains (issue 11): N vehicles at 12.5 Hz each send the
// requests of a recorded run (a `perennial record` of perennial/localization/request) to a
// running mesh's landmark selector and map store, and this measures the selection latency (a
// request written to its selection taken here) and the CPU the cloud's processes used.
//
//   bench_fleet --requests REQ.mcap --vehicles N [--seconds S] [--warmup S] [--json FILE] [--tag T]
//
// The vehicles are this process's, and they need no pose solver: each replays the recorded
// requests in order (looping, a new sortie each pass), in a partition of its own
// (vehicle/fleet-<run>-<i>), and keeps a real landmark cache (localization::DownlinkReceiver): each
// request names the cache update it applied last, as a pose solver's does, so the selector
// answers with deltas as it would for a driving vehicle and not with a cold selection each time.
// Their sends are spread evenly over the 80 ms period. The cloud's CPU is read from
// /proc/<pid>/stat of every landmark-selector and map-store whose status names this host (their
// pids come from the statuses); pin them to one core (taskset, see run.sh) for "on one core".
//
// Sustained: every request sent in the window was answered, and the p99 latency is within one
// frame period (an answer later than the next frame is late for the loop it serves).
#include <CLI/CLI.hpp>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/dds/domain.h"
#include "perennial/dds/topics.h"
#include "perennial/io/mcap_reader.h"
#include "perennial/localization/downlink.h"
#include "perennial/localization/messages.h"
#include "perennial/msg/messages.h"

namespace pd = perennial::dds;
namespace pl = perennial::localization;
namespace pm = perennial::msg;
using Clock = std::chrono::steady_clock;

namespace {

struct Args {
  std::string requests;
  int vehicles = 1;
  double seconds = 10.0;
  double warmup_s = 2.0;
  double rate_hz = 12.5;
  std::string json;
  std::string tag;
  std::string dds = "loopback";
  double wait_s = 60.0;
};

// The recorded requests of one vehicle, in order (the first vehicle found in the recording).
std::vector<pm::LocalizationRequest> ReadRequests(const std::string& path) {
  perennial::io::McapReader reader = perennial::io::McapReader::Open(path);
  std::vector<pm::LocalizationRequest> requests;
  std::string vehicle;
  reader.ReadMessages({}, [&](const perennial::io::McapMessageView& view) {
    const std::string& topic = view.channel->topic;
    if (topic.size() < pd::topics::kLocalizationRequest.name.size() ||
        !topic.ends_with(pd::topics::kLocalizationRequest.name)) {
      return true;
    }
    pm::LocalizationRequest r = pm::Decode<pm::LocalizationRequest>(view.data);
    if (vehicle.empty()) vehicle = r.vehicle_id;
    if (r.vehicle_id == vehicle) requests.push_back(std::move(r));
    return true;
  });
  if (requests.empty()) {
    throw perennial::InputError(path + " holds no " + std::string(pd::topics::kLocalizationRequest.name) +
                                " message (record it with perennial record --topic " +
                                std::string(pd::topics::kLocalizationRequest.name) + ")");
  }
  std::sort(requests.begin(), requests.end(),
            [](const auto& a, const auto& b) { return a.request_id < b.request_id; });
  return requests;
}

// utime + stime of a process, in seconds (fields 14 and 15 of /proc/<pid>/stat).
double ProcessCpuSeconds(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const size_t paren = text.rfind(')');
  if (paren == std::string::npos) return std::nan("");
  std::istringstream fields(text.substr(paren + 2));
  std::string field;
  double ticks = 0.0;
  for (int i = 3; i <= 15 && fields >> field; ++i) {
    if (i == 14 || i == 15) ticks += std::stod(field);
  }
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double at = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(at));
  const size_t hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (v[hi] - v[lo]) * (at - static_cast<double>(lo));
}

struct Vehicle {
  std::string id;
  std::unique_ptr<pd::Writer<pm::LocalizationRequest>> writer;
  pl::DownlinkReceiver downlink;
  size_t next = 0;              // index into the recorded requests
  uint64_t pass = 0;            // loops over them so far
  uint64_t open_request = 0;    // the request id awaiting its answer (0: none)
  Clock::time_point open_sent;  // when it went out
  bool open_counts = false;     // sent inside the measured window
};

int Run(const Args& args) {
  const std::vector<pm::LocalizationRequest> recorded = ReadRequests(args.requests);
  const uint64_t id_span = recorded.back().request_id + 1;  // request ids of one pass

  pd::DomainOptions options;
  options.config = args.dds;
  options.tag = args.tag.empty() ? (std::getenv("PERENNIAL_DDS_TAG") ? std::getenv("PERENNIAL_DDS_TAG") : "") : args.tag;
  const pd::Domain domain(options);
  const pd::Participant participant(domain);
  const pd::Topic<pm::LocalizationRequest> request_topic(participant, pd::topics::kLocalizationRequest);
  const pd::Topic<pm::LandmarkSelection> selection_topic(participant, pd::topics::kLandmarkSelection);
  const pd::Topic<pm::ServiceStatus> status_topic(participant, pd::topics::kServiceStatus);
  pd::Reader<pm::ServiceStatus> statuses(participant, status_topic);

  // The cloud's processes on this host, once the selector holds a map.
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  std::map<std::string, int> cloud;  // name -> pid
  const auto wait_until = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(args.wait_s));
  bool selector_ready = false;
  while (!selector_ready) {
    for (const pm::ServiceStatus& s : statuses.Read()) {
      if (s.host != host || (s.service != "landmark-selector" && s.service != "map-store")) continue;
      cloud[s.name] = s.pid;
      const auto detail = nlohmann::json::parse(s.detail_json, nullptr, false);
      if (s.service == "landmark-selector" && s.state == pm::LifecycleState::kActive && !detail.is_discarded() &&
          detail.value("map_version", uint64_t{0}) > 0) {
        selector_ready = true;
      }
    }
    if (Clock::now() > wait_until) throw perennial::InputError("no landmark selector on this host holds a map (is the mesh launched, with the same --tag?)");
    if (!selector_ready) statuses.WaitForData(std::chrono::milliseconds(200));
  }

  const std::string run = std::to_string(getpid());
  std::vector<Vehicle> vehicles(static_cast<size_t>(args.vehicles));
  std::vector<std::string> ids;
  for (int i = 0; i < args.vehicles; ++i) {
    Vehicle& v = vehicles[static_cast<size_t>(i)];
    v.id = "fleet-" + run + "-" + std::to_string(i);
    v.writer = std::make_unique<pd::Writer<pm::LocalizationRequest>>(participant, request_topic, pd::VehiclePartition(v.id));
    // Vehicles start at different places of the recorded run, as a fleet's would.
    v.next = (recorded.size() * static_cast<size_t>(i)) / static_cast<size_t>(args.vehicles);
    ids.push_back(v.id);
  }
  std::unordered_map<std::string, size_t> index;
  for (size_t i = 0; i < vehicles.size(); ++i) index[vehicles[i].id] = i;
  // One reader for every vehicle's selections (a partition each).
  pd::Reader<pm::LandmarkSelection> selections(participant, selection_topic, pd::VehiclePartitions(ids));
  for (Vehicle& v : vehicles) {
    if (!v.writer->WaitForReaders(1, std::chrono::seconds(30))) throw perennial::InputError("no selector reads " + v.id + "'s requests");
  }

  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / args.rate_hz));
  const auto start = Clock::now();
  const auto window_begin = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(args.warmup_s));
  const auto window_end = window_begin + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(args.seconds));
  std::vector<Clock::time_point> due(vehicles.size());
  for (size_t i = 0; i < vehicles.size(); ++i) due[i] = start + period * static_cast<long>(i) / static_cast<long>(vehicles.size());

  std::vector<double> latencies_ms, receive_ms;
  uint64_t sent = 0, answered = 0, superseded = 0, refused = 0, payload_bytes = 0;
  std::map<std::string, double> cpu_before;
  bool window_open = false;
  double self_before = 0.0;
  double wall_before = 0.0;
  const auto seconds_since = [&](Clock::time_point t) { return std::chrono::duration<double>(t - start).count(); };

  while (Clock::now() < window_end + std::chrono::seconds(1)) {
    const auto now = Clock::now();
    if (!window_open && now >= window_begin) {
      window_open = true;
      wall_before = seconds_since(now);
      for (const auto& [name, pid] : cloud) cpu_before[name] = ProcessCpuSeconds(pid);
      self_before = ProcessCpuSeconds(getpid());
    }
    // Sends that are due (none after the window: what is open then gets its second to arrive).
    for (size_t i = 0; i < vehicles.size() && now < window_end; ++i) {
      if (now < due[i]) continue;
      Vehicle& v = vehicles[i];
      due[i] += period;
      if (v.open_request != 0 && v.open_counts) ++superseded;  // its answer did not come within a period
      pm::LocalizationRequest m = recorded[v.next];
      pl::SelectionRequest r = pl::FromMessage(m);
      r.request_id += v.pass * id_span;
      if (r.feedback_request_id != 0) r.feedback_request_id += v.pass * id_span;
      if (v.next == 0 && v.pass > 0) r.sortie_start = true;
      v.downlink.Prepare(&r);
      v.writer->Write(pl::ToMessage(r, v.id));
      v.open_request = r.request_id;
      v.open_sent = now;
      v.open_counts = now >= window_begin;
      if (v.open_counts) ++sent;
      if (++v.next == recorded.size()) {
        v.next = 0;
        ++v.pass;
      }
    }
    Clock::time_point next_due = window_end + std::chrono::seconds(1);
    for (const auto& d : due) next_due = std::min(next_due, d);
    const auto wait = std::max(Clock::duration::zero(), next_due - Clock::now());
    selections.WaitForData(std::chrono::duration_cast<std::chrono::nanoseconds>(std::min<Clock::duration>(wait, std::chrono::milliseconds(5))));
    const auto arrived = Clock::now();
    for (const pm::LandmarkSelection& s : selections.Take(1024)) {
      const auto it = index.find(s.vehicle_id);
      if (it == index.end()) continue;
      Vehicle& v = vehicles[it->second];
      if (s.request_id != v.open_request) continue;  // a late answer to a request superseded already
      payload_bytes += pm::Encode(s).size();
      // What a pose solver does with an answer (conversion, cache update, S_k from the cache), in
      // this thread's CPU time: the vehicle's share of the downlink.
      const double receive_start = ThreadCpuSeconds();
      const pl::Selection applied = v.downlink.Receive(pl::FromMessage(s));
      if (v.open_counts) receive_ms.push_back(1e3 * (ThreadCpuSeconds() - receive_start));
      if (!applied.ok()) ++refused;
      if (v.open_counts) {
        ++answered;
        latencies_ms.push_back(std::chrono::duration<double, std::milli>(arrived - v.open_sent).count());
      }
      v.open_request = 0;
    }
  }
  const double wall = seconds_since(Clock::now()) - wall_before;
  double cpu = 0.0;
  nlohmann::json per_process = nlohmann::json::object();
  for (const auto& [name, pid] : cloud) {
    const double used = ProcessCpuSeconds(pid) - cpu_before[name];
    per_process[name] = used / wall;
    cpu += used;
  }
  // The vehicles' side must not be the limit: near a core of its own, the figures are the bench's.
  const double self_cores = (ProcessCpuSeconds(getpid()) - self_before) / wall;
  const double frame_ms = 1000.0 / args.rate_hz;
  const double p99 = Percentile(latencies_ms, 0.99);
  const bool sustained = sent > 0 && answered == sent && p99 <= frame_ms;
  nlohmann::json doc = {{"vehicles", args.vehicles},
                        {"rate_hz", args.rate_hz},
                        {"sustained", sustained},
                        {"p50_ms", Percentile(latencies_ms, 0.5)},
                        {"p99_ms", p99},
                        {"max_ms", Percentile(latencies_ms, 1.0)},
                        {"cpu_cores", cpu / wall},
                        {"cpu_cores_per_process", per_process},
                        {"bench_cpu_cores", self_cores},
                        {"vehicle_receive_ms", {{"p50", Percentile(receive_ms, 0.5)}, {"p99", Percentile(receive_ms, 0.99)}}},
                        {"requests", sent},
                        {"answered", answered},
                        {"superseded", superseded},
                        {"refused_updates", refused},
                        {"downlink_payload_bytes_per_vehicle_s", static_cast<double>(payload_bytes) / wall / args.vehicles},
                        {"window_s", args.seconds},
                        {"recorded_requests", recorded.size()}};
  std::fprintf(stderr, "bench_fleet: %d vehicles at %.1f Hz: %s; latency p50 %.2f ms, p99 %.2f ms; cloud CPU %.2f cores; %llu of %llu answered\n",
               args.vehicles, args.rate_hz, sustained ? "sustained" : "NOT sustained", Percentile(latencies_ms, 0.5), p99,
               cpu / wall, static_cast<unsigned long long>(answered), static_cast<unsigned long long>(sent));
  if (self_cores > 0.8) {
    std::fprintf(stderr, "bench_fleet: the vehicles' side used %.2f cores: it, not the cloud, may be the limit\n", self_cores);
  }
  std::printf("%s\n", doc.dump(1).c_str());
  if (!args.json.empty()) std::ofstream(args.json) << doc.dump(1) << '\n';
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  CLI::App app{"N vehicles' recorded requests against the mesh's landmark selector: selection latency and cloud CPU"};
  app.add_option("--requests", args.requests, "A perennial record of perennial/localization/request (one vehicle's run)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--vehicles", args.vehicles, "Vehicles at once")->check(CLI::Range(1, 10000))->capture_default_str();
  app.add_option("--seconds", args.seconds, "Measured window")->check(CLI::Range(1.0, 3600.0))->capture_default_str();
  app.add_option("--warmup", args.warmup_s, "Seconds before the window (cold caches fill)")->check(CLI::Range(0.0, 600.0))->capture_default_str();
  app.add_option("--rate", args.rate_hz, "Requests per second per vehicle")->check(CLI::Range(0.1, 1000.0))->capture_default_str();
  app.add_option("--json", args.json, "Write the result here too");
  app.add_option("--tag", args.tag, "Discovery/Tag of the mesh (default $PERENNIAL_DDS_TAG)");
  app.add_option("--dds", args.dds, "Cyclone DDS profile")->capture_default_str();
  app.add_option("--wait", args.wait_s, "Seconds to wait for the selector")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    return Run(args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_fleet: %s\n", e.what());
    return 1;
  }
}
