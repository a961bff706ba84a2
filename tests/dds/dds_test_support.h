#pragma once
// Helpers for DDS tests: isolated domains (a tag and wire domain id of their own per test
// process, so concurrent runs never see each other), unique topic names per test, and a fixture
// with two DDS stacks.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "perennial/common/error.h"
#include "perennial/dds/domain.h"
#include "perennial/dds/qos.h"
#include "perennial/dds/topic.h"

namespace perennial::dds::testing {

// Generous bound for discovery and delivery on loopback (normally well under a second); a
// test only waits that long when it is about to fail.
inline constexpr std::chrono::seconds kPatience{10};

inline std::string ProcessTag() {
  static const std::string tag =
      "perennial-test-" + std::to_string(::getpid()) + "-" +
      std::to_string(std::chrono::steady_clock::now().time_since_epoch().count() % 1'000'000'007);
  return tag;
}

// Local domain `local_id` on the loopback profile, on a wire domain shared by every Domain of
// this process (spread over 100..199 by process id so that concurrent runs rarely share ports;
// the tag keeps them apart when they do).
inline DomainOptions TestDomainOptions(std::uint32_t local_id) {
  DomainOptions options;
  options.domain_id = local_id;
  options.tag = ProcessTag();
  options.external_domain_id = 100 + static_cast<std::uint32_t>(::getpid()) % 100;
  return options;
}

// Reliable profiles that block long enough never to time out on a loaded machine: for tests
// about delivery, not about back-pressure.
inline QosProfileOptions PatientQos() {
  QosProfileOptions options;
  options.queue_max_blocking_ns = std::chrono::nanoseconds(kPatience).count();
  options.state_max_blocking_ns = std::chrono::nanoseconds(kPatience).count();
  return options;
}

inline std::string UniqueTopic(const std::string& base) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return "perennial_test/" + base + "/" + (info != nullptr ? info->name() : "x");
}

// Two DDS stacks in one process (distinct local domains, one wire domain) over loopback: a
// vehicle and the cloud, say.
class TwoDomains : public ::testing::Test {
 protected:
  TwoDomains()
      : domain_a_(TestDomainOptions(1)),
        domain_b_(TestDomainOptions(2)),
        a_(domain_a_),
        b_(domain_b_) {}

  // Takes from `reader` until `count` samples arrived or kPatience passed.
  template <TopicType T>
  std::vector<T> TakeAtLeast(Reader<T>& reader, std::size_t count) {
    std::vector<T> all;
    const auto deadline = std::chrono::steady_clock::now() + kPatience;
    while (all.size() < count && std::chrono::steady_clock::now() < deadline) {
      if (!reader.WaitForData(deadline - std::chrono::steady_clock::now())) break;
      for (T& sample : reader.Take()) all.push_back(std::move(sample));
    }
    return all;
  }

  // Sends `bad` (which Writer::Write refuses) the way another implementation's writer could,
  // then `good`, from A to B on a queue topic of its own; expects B's reader to deliver `good`
  // and to count `bad` as rejected with an error that contains `error`, without throwing.
  template <TopicType T>
  void ExpectRejectedAndSkipped(const T& bad, const T& good, const std::string& error) {
    const std::string name = UniqueTopic(std::string(msg::MessageTraits<T>::kTypeName.substr(16)));
    Topic<T> topic_a(a_, name, "queue", PatientQos());
    Topic<T> topic_b(b_, name, "queue", PatientQos());
    Writer<T> writer(a_, topic_a);
    Reader<T> reader(b_, topic_b);
    ASSERT_TRUE(writer.WaitForReaders(1, kPatience));
    EXPECT_THROW(writer.Write(bad), InputError);
    BorrowArena arena;
    typename TopicTraits<T>::CType sample{};
    TopicTraits<T>::ToC(bad, &sample, &arena);
    ASSERT_EQ(dds_write(writer.handle(), &sample), DDS_RETCODE_OK);
    writer.Write(good);

    TakeStats stats;
    std::vector<T> delivered;
    const auto deadline = std::chrono::steady_clock::now() + kPatience;
    while (delivered.size() + stats.rejected < 2 && std::chrono::steady_clock::now() < deadline) {
      if (!reader.WaitForData(deadline - std::chrono::steady_clock::now())) break;
      for (T& m : reader.Take(64, &stats)) delivered.push_back(std::move(m));
    }
    ASSERT_EQ(delivered.size(), 1u);
    EXPECT_TRUE(delivered[0] == good);
    EXPECT_EQ(stats.rejected, 1u);
    EXPECT_NE(stats.first_error.find(error), std::string::npos) << stats.first_error;
  }

  Domain domain_a_;
  Domain domain_b_;
  Participant a_;
  Participant b_;
};

}  // namespace perennial::dds::testing
