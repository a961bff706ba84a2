#include "perennial/features/extractor.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "perennial/common/error.h"

namespace perennial::features {

std::string_view DetectorName(Detector detector) {
  switch (detector) {
    case Detector::kOrb: return "orb";
    case Detector::kBrisk: return "brisk";
    case Detector::kAkaze: return "akaze";
  }
  return "unknown";
}

std::string_view DescriptorName(Descriptor descriptor) {
  switch (descriptor) {
    case Descriptor::kOrb: return "orb";
    case Descriptor::kBrisk: return "brisk";
    case Descriptor::kAkaze: return "akaze";
  }
  return "unknown";
}

Detector ParseDetector(std::string_view name) {
  for (Detector d : {Detector::kOrb, Detector::kBrisk, Detector::kAkaze}) {
    if (name == DetectorName(d)) return d;
  }
  throw InputError("unknown keypoint detector '" + std::string(name) +
                   "'; expected one of orb, brisk, akaze");
}

Descriptor ParseDescriptor(std::string_view name) {
  for (Descriptor d : {Descriptor::kOrb, Descriptor::kBrisk, Descriptor::kAkaze}) {
    if (name == DescriptorName(d)) return d;
  }
  throw InputError("unknown descriptor '" + std::string(name) +
                   "'; expected one of orb, brisk, akaze");
}

std::uint32_t DescriptorBytes(Descriptor descriptor) {
  switch (descriptor) {
    case Descriptor::kOrb: return 32;
    case Descriptor::kBrisk: return 64;
    case Descriptor::kAkaze: return 61;
  }
  return 0;
}

ExtractorOptions ForRig(ExtractorOptions options, std::size_t cameras) {
  if (options.keypoints_per_rig > 0 && cameras > 0) {
    const auto n = static_cast<std::size_t>(options.keypoints_per_rig);
    options.max_keypoints = static_cast<int>(std::max<std::size_t>(1, (n + cameras - 1) / cameras));
  }
  return options;
}

bool ExtractorOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& reason) {
    if (why != nullptr) *why = "ExtractorOptions: " + reason;
    return false;
  };
  if (max_keypoints < 1) return fail("max_keypoints must be at least 1");
  if (keypoints_per_rig < 0) return fail("keypoints_per_rig must be >= 0 (0: max_keypoints per image)");
  if (!(oversampling >= 1.0) || !std::isfinite(oversampling)) {
    return fail("oversampling must be a finite number >= 1");
  }
  if (cell_size_px < 0) return fail("cell_size_px must be >= 0 (0 = automatic)");
  if (orb_fast_threshold < 1 || orb_fast_threshold > 254) {
    return fail("orb_fast_threshold must be in [1, 254]");
  }
  if (orb_levels < 1 || orb_levels > 16) return fail("orb_levels must be in [1, 16]");
  if (!(orb_scale_factor > 1.0 && orb_scale_factor <= 2.0)) {
    return fail("orb_scale_factor must be in (1, 2]");
  }
  if (brisk_threshold < 1 || brisk_threshold > 254) {
    return fail("brisk_threshold must be in [1, 254]");
  }
  if (brisk_octaves < 0 || brisk_octaves > 8) return fail("brisk_octaves must be in [0, 8]");
  if (!(akaze_threshold > 0.0) || !std::isfinite(akaze_threshold)) {
    return fail("akaze_threshold must be a finite number > 0");
  }
  if (descriptor == Descriptor::kAkaze && detector != Detector::kAkaze) {
    return fail("the akaze descriptor needs akaze keypoints (it reads their scale-space octave)");
  }
  return true;
}

namespace {

// Order of the grid rounds: the strongest keypoint of every cell, then the second of every cell,
// and so on; within a round by response. Returns indices into `keypoints`.
std::vector<int> SpreadOrder(const std::vector<cv::KeyPoint>& keypoints, int width, int height,
                             double cell_size) {
  const int cols = std::max(1, static_cast<int>(std::ceil(width / cell_size)));
  const int rows = std::max(1, static_cast<int>(std::ceil(height / cell_size)));
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<int> cell(keypoints.size());
  for (size_t i = 0; i < keypoints.size(); ++i) {
    const int c = std::clamp(static_cast<int>(keypoints[i].pt.x / cell_size), 0, cols - 1);
    const int r = std::clamp(static_cast<int>(keypoints[i].pt.y / cell_size), 0, rows - 1);
    cell[i] = r * cols + c;
  }
  // Index ties break the order so that the result does not depend on the sort's stability.
  auto stronger = [&](int a, int b) {
    if (keypoints[a].response != keypoints[b].response) {
      return keypoints[a].response > keypoints[b].response;
    }
    return a < b;
  };
  std::sort(order.begin(), order.end(), stronger);
  std::vector<int> rank(keypoints.size());
  std::vector<int> taken(static_cast<size_t>(cols) * rows, 0);
  for (int i : order) rank[i] = taken[cell[i]]++;
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    if (rank[a] != rank[b]) return rank[a] < rank[b];
    return stronger(a, b);
  });
  return order;
}

void KeepSpread(std::vector<cv::KeyPoint>* keypoints, cv::Mat* descriptors, size_t count,
                int width, int height, double cell_size) {
  const std::vector<int> order = SpreadOrder(*keypoints, width, height, cell_size);
  const size_t n = std::min(count, order.size());
  std::vector<cv::KeyPoint> kept(n);
  cv::Mat kept_descriptors;
  if (descriptors != nullptr) kept_descriptors.create(static_cast<int>(n), descriptors->cols,
                                                      descriptors->type());
  for (size_t i = 0; i < n; ++i) {
    kept[i] = (*keypoints)[order[i]];
    if (descriptors != nullptr) descriptors->row(order[i]).copyTo(kept_descriptors.row(i));
  }
  *keypoints = std::move(kept);
  if (descriptors != nullptr) *descriptors = kept_descriptors;
}

cv::Mat GreyView(const msg::Image& image, cv::Mat* storage) {
  const int w = static_cast<int>(image.width);
  const int h = static_cast<int>(image.height);
  auto* data = const_cast<std::uint8_t*>(image.data.data());  // wrapped read-only below
  if (image.encoding == "mono8") return cv::Mat(h, w, CV_8UC1, data, image.step);
  if (image.encoding == "mono16") {
    cv::Mat(h, w, CV_16UC1, data, image.step).convertTo(*storage, CV_8U, 1.0 / 256.0);
    return *storage;
  }
  if (image.encoding == "bgr8") {
    cv::cvtColor(cv::Mat(h, w, CV_8UC3, data, image.step), *storage, cv::COLOR_BGR2GRAY);
  } else if (image.encoding == "rgb8") {
    cv::cvtColor(cv::Mat(h, w, CV_8UC3, data, image.step), *storage, cv::COLOR_RGB2GRAY);
  } else if (image.encoding == "bgra8") {
    cv::cvtColor(cv::Mat(h, w, CV_8UC4, data, image.step), *storage, cv::COLOR_BGRA2GRAY);
  } else if (image.encoding == "rgba8") {
    cv::cvtColor(cv::Mat(h, w, CV_8UC4, data, image.step), *storage, cv::COLOR_RGBA2GRAY);
  } else {
    throw InputError("FeatureExtractor: image encoding '" + image.encoding + "' is not supported");
  }
  return *storage;
}

}  // namespace

struct FeatureExtractor::Impl {
  ExtractorOptions options;
  cv::Ptr<cv::Feature2D> detector;
  cv::Ptr<cv::Feature2D> descriptor;
  cv::Mat grey_storage;
};

FeatureExtractor::FeatureExtractor(const ExtractorOptions& options) : impl_(new Impl) {
  std::string why;
  if (!options.Check(&why)) throw InputError(why);
  impl_->options = options;
  const int candidates =
      static_cast<int>(std::ceil(options.max_keypoints * options.oversampling));
  cv::Ptr<cv::ORB> orb;
  auto make_orb = [&] {
    // Edge threshold 31 = ORB's patch size: every detected keypoint can be described.
    return cv::ORB::create(candidates, static_cast<float>(options.orb_scale_factor),
                           options.orb_levels, 31, 0, 2, cv::ORB::HARRIS_SCORE, 31,
                           options.orb_fast_threshold);
  };
  auto make_brisk = [&] { return cv::BRISK::create(options.brisk_threshold, options.brisk_octaves); };
  auto make_akaze = [&] {
    return cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB, 0, 3,
                             static_cast<float>(options.akaze_threshold));
  };
  switch (options.detector) {
    case Detector::kOrb: impl_->detector = make_orb(); break;
    case Detector::kBrisk: impl_->detector = make_brisk(); break;
    case Detector::kAkaze: impl_->detector = make_akaze(); break;
  }
  if (static_cast<int>(options.detector) == static_cast<int>(options.descriptor)) {
    impl_->descriptor = impl_->detector;
  } else {
    switch (options.descriptor) {
      case Descriptor::kOrb: impl_->descriptor = make_orb(); break;
      case Descriptor::kBrisk: impl_->descriptor = make_brisk(); break;
      case Descriptor::kAkaze: impl_->descriptor = make_akaze(); break;
    }
  }
}

FeatureExtractor::~FeatureExtractor() = default;
FeatureExtractor::FeatureExtractor(FeatureExtractor&&) noexcept = default;
FeatureExtractor& FeatureExtractor::operator=(FeatureExtractor&&) noexcept = default;

const ExtractorOptions& FeatureExtractor::options() const { return impl_->options; }

std::uint32_t FeatureExtractor::descriptor_bytes() const {
  return DescriptorBytes(impl_->options.descriptor);
}

msg::CameraFeatures FeatureExtractor::Extract(const msg::Image& image, std::uint32_t camera_index) {
  msg::Validate(image);
  const ExtractorOptions& o = impl_->options;
  const cv::Mat grey = GreyView(image, &impl_->grey_storage);
  const int w = grey.cols;
  const int h = grey.rows;
  const double cell_size =
      o.cell_size_px > 0
          ? static_cast<double>(o.cell_size_px)
          : std::max(8.0, std::sqrt(static_cast<double>(w) * h / (0.5 * o.max_keypoints)));

  std::vector<cv::KeyPoint> keypoints;
  impl_->detector->detect(grey, keypoints);
  // Descriptors may drop keypoints near the border (BRISK's pattern is larger than ORB's patch),
  // so half as many again as the budget are described, then the spread is taken again.
  const size_t budget = static_cast<size_t>(o.max_keypoints);
  KeepSpread(&keypoints, nullptr, budget + budget / 2, w, h, cell_size);
  cv::Mat descriptors;
  if (!keypoints.empty()) impl_->descriptor->compute(grey, keypoints, descriptors);
  if (keypoints.empty()) descriptors.release();
  const std::uint32_t bytes = descriptor_bytes();
  Check(descriptors.empty() ||
            (descriptors.type() == CV_8U && descriptors.cols == static_cast<int>(bytes) &&
             descriptors.rows == static_cast<int>(keypoints.size())),
        "FeatureExtractor: OpenCV returned descriptors of an unexpected shape");
  KeepSpread(&keypoints, descriptors.empty() ? nullptr : &descriptors, budget, w, h, cell_size);

  msg::CameraFeatures f;
  f.camera_index = camera_index;
  f.descriptor_bytes = bytes;
  const size_t n = keypoints.size();
  f.x.resize(n);
  f.y.resize(n);
  f.size.resize(n);
  f.angle.resize(n);
  f.response.resize(n);
  f.descriptors.resize(n * bytes);
  for (size_t i = 0; i < n; ++i) {
    const cv::KeyPoint& k = keypoints[i];
    f.x[i] = k.pt.x;
    f.y[i] = k.pt.y;
    f.size[i] = k.size;
    f.angle[i] = k.angle;
    f.response[i] = k.response;
    std::memcpy(f.descriptors.data() + i * bytes, descriptors.ptr(static_cast<int>(i)), bytes);
  }
  return f;
}

msg::Image ReadImageFile(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw NotFoundError("image file " + path.string() + " does not exist");
  }
  const cv::Mat mat = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (mat.empty()) throw InputError("image file " + path.string() + " does not decode");
  msg::Image image;
  if (mat.type() == CV_8UC1) {
    image.encoding = "mono8";
  } else if (mat.type() == CV_8UC3) {
    image.encoding = "bgr8";
  } else {
    throw InputError("image file " + path.string() + " is neither 8-bit grey nor 8-bit colour");
  }
  image.width = static_cast<std::uint32_t>(mat.cols);
  image.height = static_cast<std::uint32_t>(mat.rows);
  image.step = static_cast<std::uint32_t>(mat.cols * mat.elemSize());
  image.data.resize(static_cast<size_t>(image.step) * image.height);
  for (int r = 0; r < mat.rows; ++r) {
    std::memcpy(image.data.data() + static_cast<size_t>(r) * image.step, mat.ptr(r), image.step);
  }
  return image;
}

}  // namespace perennial::features
