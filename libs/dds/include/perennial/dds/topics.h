#pragma once
// Every topic of the mesh, declared once: its name, its message type, its QoS class (qos.h) and
// whether it lives in each vehicle's partition "vehicle/<id>". Services get their topics from
// here and never spell a name:
//
//   Topic selection(participant, topics::kLandmarkSelection);
//   Writer<msg::LandmarkSelection> down(participant, selection, VehiclePartition(vehicle_id));
//
// Why each class:
//   stream  high-rate vehicle streams (camera rate or faster): best-effort, keep-last; a lost
//           sample is superseded by the next one within a frame, a late one is worse than none
//           (lifespan), and a silent stream is noticed (deadline).
//   integrated  a stream whose reader sums its samples (odometry): as stream, but reliable and
//           deeper, since a lost sample is not superseded by the next.
//   state   what has a newest value per key, reliably: latched descriptions and versions that a
//           late joiner must see (transient-local), and per-vehicle exchanges where only the
//           newest sample matters, so a slow link or reader never works through a backlog
//           (keep-last 1 per key also lets a reliable writer drop a superseded sample still in
//           flight).
//   queue   work items that must all arrive, in order: reliable keep-all with bounded
//           resources; a writer that outruns its readers is held back (Writer::TryWrite returns
//           false), which paces chunked uploads, snapshots and commits. Cyclone fragments a
//           large sample itself; chunking (msg/chunking.h) keeps samples small enough to resume
//           and to interleave.
#include <span>
#include <string>
#include <string_view>
#include <tuple>

#include "perennial/dds/qos.h"
#include "perennial/dds/topic.h"
#include "perennial/dds/traits.h"

namespace perennial::dds {
namespace topics {

// ---- online localization, per vehicle ----

// Vehicle -> selector, once per frame. state: reliable, because a request carries the feedback
// O_{k-1} and spans several fragments that best-effort would lose as a whole on the uplink;
// keep-last 1 per vehicle, because a selector that falls behind should answer the newest frame.
inline constexpr TopicSpec<msg::LocalizationRequest> kLocalizationRequest{
    "perennial/localization/request", kStateQos, true};
// Selector -> vehicle, the downlink: each selection as an update of the vehicle's landmark cache
// (localization/downlink.h), ~1-3 kB under a 25 kB/s budget (a few fragments) instead of the
// ~80 kB of the selection whole. state: reliable, since an update must arrive whole to be
// applied; keep-last 1 per vehicle, so the bandwidth-limited link never carries a superseded
// one. Dropping a superseded update is safe: the vehicle applies only the answer to its open
// request, and its next request names the last update it applied, which the selector answers
// against. Transient-local hands a restarted pose solver the newest sample, which it refuses
// (it answers no open request of the new process).
inline constexpr TopicSpec<msg::LandmarkSelection> kLandmarkSelection{
    "perennial/localization/selection", kStateQos, true};
// Pose solver -> everyone, once per frame. stream: the newest estimate is what a monitor
// wants, a lost one is replaced within a frame, and the feedback the selector needs travels in
// the next request, not here.
inline constexpr TopicSpec<msg::PoseEstimate> kPoseEstimate{"perennial/localization/pose",
                                                            kStreamQos, true};

// ---- vehicle sensors and front-end, per vehicle ----

// Camera front-end -> pose solver. stream: at camera rate, on the vehicle; a stale frame is
// worthless.
inline constexpr TopicSpec<msg::FeatureFrame> kFeatures{"perennial/vehicle/features", kStreamQos,
                                                        true};
// The odometry service's pose increments with covariance (the pose solver's prior). integrated:
// the prior is their sum, so each must arrive (best-effort, bench/malformed lost increments to a
// loaded loopback in 2 to 3 plays of ~200, and those frames waited for them in vain).
inline constexpr TopicSpec<msg::WheelOdometry> kOdometry{"perennial/vehicle/odometry",
                                                         kIntegratedQos, true};
// The wheel sensor's increments, the odometry service's input. integrated, as the odometry.
inline constexpr TopicSpec<msg::WheelOdometry> kWheelOdometry{"perennial/vehicle/wheel_odometry",
                                                              kIntegratedQos, true};
// Inertial measurements. stream.
inline constexpr TopicSpec<msg::Imu> kImu{"perennial/vehicle/imu", kStreamQos, true};
// Camera images (keyed by vehicle and camera). stream: the largest samples of the mesh; a
// reliable image stream would stall the front-end behind one lost fragment.
inline constexpr TopicSpec<msg::Image> kImages{"perennial/vehicle/images", kStreamQos, true};
// The vehicle's pose fix before it starts (its GNSS/INS solution; `perennial play` sends the
// recording's /reference/pose at the first frame): the first frame is tracked from it. state: latched, so a pose solver that starts or
// restarts after it was sent still gets it.
inline constexpr TopicSpec<msg::PoseStamped> kFix{"perennial/vehicle/fix", kStateQos, true};
// The vehicle's GNSS receiver: position fixes in the map frame (child_frame_id "gnss", no
// orientation), as they come. stream: a late fix is worth nothing, the next is a fraction of a
// second away. The pose solver relocalizes around them while it has no pose and refuses a pose
// they contradict (localization::PoseTracker::AddPositionFix).
inline constexpr TopicSpec<msg::PoseStamped> kGnss{"perennial/vehicle/gnss", kStreamQos, true};
// The rig's calibration, announced once. state: latched, so a service that starts later gets it.
inline constexpr TopicSpec<msg::RigDescription> kRig{"perennial/vehicle/rig", kStateQos, true};
// The vehicle's downlink budget for the selector's answers (bytes per second), announced by the
// vehicle; the pose solver forwards it in every request. state: latched, so a pose solver that
// starts or restarts after it was sent still gets it.
inline constexpr TopicSpec<msg::VehicleLink> kVehicleLink{"perennial/vehicle/link", kStateQos,
                                                          true};

// ---- sortie upload, per vehicle ----

// Vehicle -> ingest. queue: every chunk must arrive; back-pressure paces the upload to what the
// link and the ingest take.
inline constexpr TopicSpec<msg::SortieChunk> kUploadChunk{"perennial/upload/chunk", kQueueQos,
                                                          true};
// Ingest -> vehicle. state: latched per upload, so a vehicle that reconnects learns which chunks
// are missing and resumes.
inline constexpr TopicSpec<msg::UploadStatus> kUploadStatus{"perennial/upload/status", kStateQos,
                                                            true};

// ---- the map ----

// Map store -> everyone. state: latched per map, so replicas and late joiners start from the
// newest version.
inline constexpr TopicSpec<msg::MapVersion> kMapVersion{"perennial/map/version", kStateQos, false};
// Replica -> map store. queue: every request is answered.
inline constexpr TopicSpec<msg::MapRequest> kMapRequest{"perennial/map/request", kQueueQos, false};
// Map store -> replica, snapshots and deltas in chunks. queue: every chunk, in order, paced by
// the slowest replica.
inline constexpr TopicSpec<msg::MapChunk> kMapChunk{"perennial/map/chunk", kQueueQos, false};
// Ingest / summarizer -> map store, in chunks. queue: a commit is never lost or reordered.
inline constexpr TopicSpec<msg::CommitRequest> kMapCommit{"perennial/map/commit", kQueueQos, false};
// Map store -> the committer. queue: one answer per commit, which its sender waits for (one
// instance per commit would make a latched topic grow without bound).
inline constexpr TopicSpec<msg::CommitResult> kMapCommitResult{"perennial/map/commit_result",
                                                               kQueueQos, false};

// ---- summarization ----

inline constexpr TopicSpec<msg::SummarizeRequest> kSummarizeRequest{"perennial/summarize/request",
                                                                    kQueueQos, false};
inline constexpr TopicSpec<msg::SummarizeResult> kSummarizeResult{"perennial/summarize/result",
                                                                  kQueueQos, false};

// ---- health ----

// Every service, latched per instance, so `perennial status` sees all of them when it joins.
inline constexpr TopicSpec<msg::ServiceStatus> kServiceStatus{"perennial/service/status", kStateQos,
                                                              false};

// Every spec above, typed (for code that handles each topic, e.g. a recorder):
//   std::apply([&](const auto&... spec) { (Record(spec), ...); }, kAllTopicSpecs);
inline constexpr std::tuple kAllTopicSpecs{kLocalizationRequest,
                                           kLandmarkSelection,
                                           kPoseEstimate,
                                           kFeatures,
                                           kOdometry,
                                           kWheelOdometry,
                                           kImu,
                                           kImages,
                                           kFix,
                                           kGnss,
                                           kRig,
                                           kVehicleLink,
                                           kUploadChunk,
                                           kUploadStatus,
                                           kMapVersion,
                                           kMapRequest,
                                           kMapChunk,
                                           kMapCommit,
                                           kMapCommitResult,
                                           kSummarizeRequest,
                                           kSummarizeResult,
                                           kServiceStatus};

}  // namespace topics

// One row of the table without its type: for tools that list topics.
struct TopicInfo {
  std::string_view name;
  std::string_view type_name;  // msg::MessageTraits<T>::kTypeName
  std::string_view qos;
  bool per_vehicle = false;
  std::string_view idl_file;  // msg::MessageTraits<T>::kIdlFile (its schema: msg::SchemaFor)
  // TopicTraits<T>::Descriptor: the type, for untyped topics (serialized.h).
  const dds_topic_descriptor_t* (*descriptor)() = nullptr;
};

// Every topic of the mesh, in the order of topics::kAllTopicSpecs.
std::span<const TopicInfo> AllTopics();

// The partition of one vehicle's topics, "vehicle/<id>". Throws InputError for an empty id or
// one with a wildcard character ('*', '?') or a backslash.
Partitions VehiclePartition(std::string_view vehicle_id);
// The partitions of several vehicles (a selector serving them); throws like VehiclePartition.
Partitions VehiclePartitions(std::span<const std::string> vehicle_ids);
// Every vehicle's partition, "vehicle/*": for readers only (a writer refuses wildcards).
Partitions AllVehiclesPartition();

// The bytes a sample of `payload_bytes` (its CDR encoding) costs on the wire, estimated from the
// RTPS message structure of Cyclone's defaults: one UDP datagram (28 bytes of IP and UDP headers,
// a 20-byte RTPS header, a 32-byte DATA or 36-byte DATA_FRAG submessage with its inline QoS and a
// 12-byte INFO_TS) per FragmentSize (1344 bytes) of payload. Acknowledgements and heartbeats of
// reliable topics come on top (a few per cent). Cyclone 0.10 has no per-writer byte counter.
std::size_t WireBytesEstimate(std::size_t payload_bytes);

}  // namespace perennial::dds
