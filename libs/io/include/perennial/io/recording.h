#pragma once
// Typed recordings: MCAP files whose channels carry perennial::msg types, each with its OMG IDL
// schema (`omgidl`) and CDR messages (`cdr`), the bytes DDS puts on the wire. Sorties, imported
// datasets and topic captures are all recordings, so one reader serves them all.
//
// The topic names of recordings are declared here, once.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/io/mcap_reader.h"
#include "perennial/io/mcap_writer.h"
#include "perennial/msg/messages.h"
#include "perennial/msg/messages_schema.h"

namespace perennial::io {

namespace topics {
inline constexpr std::string_view kRig = "/rig";                        // RigDescription, latched
inline constexpr std::string_view kImu = "/imu";                        // Imu
inline constexpr std::string_view kWheelOdometry = "/odometry/wheel";   // WheelOdometry
inline constexpr std::string_view kFeatures = "/features";              // FeatureFrame
inline constexpr std::string_view kGroundTruthPose = "/ground_truth/pose";  // PoseStamped, world_from_body
// PoseStamped: a GNSS position fix in the map frame; child_frame_id msg::kGnssFrame, orientation unused.
inline constexpr std::string_view kGnssFix = "/gnss/fix";
// PoseStamped world_from_body: the vehicle's own trajectory estimate (GNSS/INS), by which the map
// update poses a sortie where the localization cannot; without it the ground truth serves.
inline constexpr std::string_view kReferencePose = "/reference/pose";
// FeatureAssociations (messages_sim.h) of simulated sorties: the true landmark of each keypoint.
inline constexpr std::string_view kGroundTruthAssociations = "/ground_truth/associations";
// Image topic of one camera of the rig: "/camera/<name>/image".
std::string CameraImage(std::string_view camera_name);
}  // namespace topics

// Channel metadata key naming the QoS class a topic is offered with ("stream", "state", "queue"),
// so that a replayer re-publishes a latched topic as latched.
inline constexpr std::string_view kQosMetadataKey = "perennial.qos";

class RecordingWriter {
 public:
  static RecordingWriter Open(const std::filesystem::path& path, const McapWriterOptions& options = {});

  // Writes `message` on `topic` at log time = publish time = header.stamp_ns. The first message
  // of a topic fixes its type (a second type on the same topic throws InvariantError) and its QoS
  // class ("state" for latched descriptions, "stream" otherwise). Invalid messages (msg::Validate)
  // throw InputError and nothing is written.
  template <msg::Message T>
  void Write(std::string_view topic, const T& message, std::string_view qos = "stream") {
    // Unqualified, so that argument-dependent lookup finds the overloads of message headers
    // included after this one (a qualified msg::Validate sees only those declared above).
    Validate(message);
    ChannelState& channel = Channel(topic, msg::SchemaFor<T>(), qos);
    writer_.Write(channel.id, channel.sequence++, message.header.stamp_ns, message.header.stamp_ns,
                  Encode(message));
  }

  // Finishes the file (summary, footer) and moves it into place; see McapWriter::Close.
  void Close();
  uint64_t message_count() const { return writer_.message_count(); }

 private:
  explicit RecordingWriter(McapWriter writer) : writer_(std::move(writer)) {}
  struct ChannelState {
    uint16_t id;
    std::string schema;
    uint32_t sequence = 0;
  };
  ChannelState& Channel(std::string_view topic, const msg::MessageSchema& schema, std::string_view qos);

  McapWriter writer_;
  std::map<std::string, uint16_t, std::less<>> schema_ids_;
  std::map<std::string, ChannelState, std::less<>> channels_;
};

// Decodes every message of `topic` as T, in log-time order. Throws InputError when the topic's
// schema is not T's (naming both) or a message does not decode; returns nothing for an absent topic.
template <msg::Message T>
std::vector<T> ReadTopic(McapReader& reader, std::string_view topic) {
  std::vector<T> out;
  McapReadOptions options;
  options.topics.emplace_back(topic);
  reader.ReadMessages(options, [&](const McapMessageView& view) {
    const std::string_view expected = msg::MessageTraits<T>::kTypeName;
    if (view.schema == nullptr || view.schema->name != expected) {
      throw InputError(reader.path().string() + ": topic " + std::string(topic) + " carries " +
                       (view.schema ? view.schema->name : std::string("no schema")) + ", expected " +
                       std::string(expected));
    }
    out.push_back(msg::Decode<T>(view.data));
    return true;
  });
  return out;
}

}  // namespace perennial::io
