#include "perennial/msg/any_message.h"

#include <string>

#include "perennial/common/error.h"

namespace perennial::msg {
namespace {

// Calls f.template operator()<T>() for the type T named `name`; false when none is.
template <typename F, size_t I = 0>
bool Visit(std::string_view name, F&& f) {
  if constexpr (I == std::tuple_size_v<AllMessageTypes>) {
    return false;
  } else {
    using T = std::tuple_element_t<I, AllMessageTypes>;
    if (MessageTraits<T>::kTypeName == name) {
      f.template operator()<T>();
      return true;
    }
    return Visit<F, I + 1>(name, std::forward<F>(f));
  }
}

}  // namespace

bool IsMessageType(std::string_view type_name) {
  return Visit(type_name, []<typename T>() {});
}

void DecodeAs(std::string_view type_name, std::span<const std::uint8_t> bytes) {
  const bool known = Visit(type_name, [bytes]<typename T>() { (void)Decode<T>(bytes); });
  if (!known) throw NotFoundError("'" + std::string(type_name) + "' is not a message type of perennial::msg");
}

}  // namespace perennial::msg
