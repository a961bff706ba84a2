#pragma once
// Binds each domain message type (perennial::msg, libs/msg) to the C struct idlc generates for it
// and to its topic descriptor. The conversions live in one file per IDL file
// (libs/dds/src/convert_<file>.cc):
//
//   ToC    fills a C sample that BORROWS the storage of the domain value and of `arena`
//          (strings point at std::string data, sequences at std::vector data with
//          _release = false). The sample is valid while both live and must only be written,
//          never freed with dds_sample_free nor deserialized into.
//   FromC  copies a C sample (a loan from dds_take) into a domain value and validates it:
//          throws InputError for a malformed sample.
#include <dds/dds.h>

#include <cstddef>
#include <memory>
#include <vector>

// idlc's C headers (perennial/msg/<idl file>.h) and the domain types (perennial/msg/messages*.h).
#include "perennial/msg/chunk.h"
#include "perennial/msg/features.h"
#include "perennial/msg/geometry.h"
#include "perennial/msg/localization.h"
#include "perennial/msg/map.h"
#include "perennial/msg/messages.h"
#include "perennial/msg/messages_localization.h"
#include "perennial/msg/messages_map.h"
#include "perennial/msg/messages_service.h"
#include "perennial/msg/messages_upload.h"
#include "perennial/msg/messages_vehicle.h"
#include "perennial/msg/rig.h"
#include "perennial/msg/sensors.h"
#include "perennial/msg/service.h"
#include "perennial/msg/upload.h"
#include "perennial/msg/vehicle.h"

namespace perennial::dds {

// Owns the temporary C arrays a borrowed sample needs (e.g. the C structs of a sequence of
// cameras); freed with the arena.
class BorrowArena {
 public:
  template <typename T>
  T* Array(std::size_t count) {
    if (count == 0) return nullptr;
    std::shared_ptr<T[]> block(new T[count]());
    T* raw = block.get();
    blocks_.push_back(std::move(block));
    return raw;
  }

 private:
  std::vector<std::shared_ptr<void>> blocks_;
};

template <typename T>
struct TopicTraits;

#define PERENNIAL_DDS_TRAITS(Type)                                                             \
  template <>                                                                                  \
  struct TopicTraits<msg::Type> {                                                              \
    using CType = perennial_msg_##Type;                                                        \
    static const dds_topic_descriptor_t* Descriptor() { return &perennial_msg_##Type##_desc; } \
    static void ToC(const msg::Type& in, CType* out, BorrowArena* arena);                      \
    static msg::Type FromC(const CType& in);                                                   \
  }
PERENNIAL_DDS_TRAITS(PoseStamped);
PERENNIAL_DDS_TRAITS(Image);
PERENNIAL_DDS_TRAITS(Imu);
PERENNIAL_DDS_TRAITS(WheelOdometry);
PERENNIAL_DDS_TRAITS(RigDescription);
PERENNIAL_DDS_TRAITS(VehicleLink);
PERENNIAL_DDS_TRAITS(FeatureFrame);
PERENNIAL_DDS_TRAITS(MapVersion);
PERENNIAL_DDS_TRAITS(CommitRequest);
PERENNIAL_DDS_TRAITS(CommitResult);
PERENNIAL_DDS_TRAITS(MapRequest);
PERENNIAL_DDS_TRAITS(MapChunk);
PERENNIAL_DDS_TRAITS(SummarizeRequest);
PERENNIAL_DDS_TRAITS(SummarizeResult);
PERENNIAL_DDS_TRAITS(LocalizationRequest);
PERENNIAL_DDS_TRAITS(LandmarkSelection);
PERENNIAL_DDS_TRAITS(PoseEstimate);
PERENNIAL_DDS_TRAITS(SortieChunk);
PERENNIAL_DDS_TRAITS(UploadStatus);
PERENNIAL_DDS_TRAITS(ServiceStatus);
#undef PERENNIAL_DDS_TRAITS

// A message type that can be a topic.
template <typename T>
concept TopicType = msg::Message<T> && requires {
  typename TopicTraits<T>::CType;
};

}  // namespace perennial::dds
