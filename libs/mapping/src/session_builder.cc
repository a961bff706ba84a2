#include "perennial/mapping/session_builder.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>

#include "perennial/common/error.h"
#include "perennial/io/mcap_reader.h"
#include "perennial/io/recording.h"
#include "perennial/msg/rig_conversion.h"

namespace perennial::mapping {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The keypoints of one camera at one keyframe.
struct Image {
  uint32_t keyframe = 0;
  uint32_t camera = 0;
  const msg::CameraFeatures* features = nullptr;
  geometry::Rigid3d map_from_camera;
  std::vector<Eigen::Vector3f> rays_in_map;  // NaN where the pixel does not unproject
  uint32_t first_node = 0;                   // global index of keypoint 0
};

class UnionFind {
 public:
  UnionFind(size_t size, const std::vector<uint32_t>& image_of_node)
      : parent_(size), images_(size) {
    std::iota(parent_.begin(), parent_.end(), 0u);
    for (size_t i = 0; i < size; ++i) images_[i] = {image_of_node[i]};
  }
  uint32_t Find(uint32_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  // Joins the tracks of a and b unless they share an image; false when refused.
  bool Union(uint32_t a, uint32_t b) {
    uint32_t ra = Find(a);
    uint32_t rb = Find(b);
    if (ra == rb) return true;
    if (images_[ra].size() < images_[rb].size()) std::swap(ra, rb);
    for (uint32_t image : images_[rb]) {
      if (std::find(images_[ra].begin(), images_[ra].end(), image) != images_[ra].end()) {
        return false;
      }
    }
    parent_[rb] = ra;
    images_[ra].insert(images_[ra].end(), images_[rb].begin(), images_[rb].end());
    images_[rb].clear();
    images_[rb].shrink_to_fit();
    return true;
  }

 private:
  std::vector<uint32_t> parent_;
  std::vector<std::vector<uint32_t>> images_;
};

double DegToRad(double deg) { return deg * std::numbers::pi / 180.0; }

// Index of the descriptor with the least total Hamming distance to the others.
size_t Medoid(const std::vector<const uint8_t*>& descriptors, size_t bytes) {
  size_t best = 0;
  uint64_t best_sum = std::numeric_limits<uint64_t>::max();
  for (size_t i = 0; i < descriptors.size(); ++i) {
    uint64_t sum = 0;
    for (size_t j = 0; j < descriptors.size(); ++j) {
      if (i != j) sum += features::HammingDistance(descriptors[i], descriptors[j], bytes);
    }
    if (sum < best_sum) {
      best_sum = sum;
      best = i;
    }
  }
  return best;
}

}  // namespace

bool SessionBuilderOptions::Check(std::string* why) const {
  if (!matching.Check(why)) return false;
  if (!(max_epipolar_deg > 0.0 && max_epipolar_deg < 90.0)) {
    if (why != nullptr) *why = "max_epipolar_deg must be in (0, 90)";
    return false;
  }
  if (match_window < 1) {
    if (why != nullptr) *why = "match_window must be >= 1";
    return false;
  }
  return triangulation.Check(why);
}

SessionBuild BuildSession(const geometry::CameraRig& rig, const std::vector<Keyframe>& keyframes,
                          const std::string& name, const SessionBuilderOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InputError("session builder options: " + why);
  if (keyframes.empty()) throw InputError("session builder: no keyframes");

  // ---- images, rays and global keypoint numbering
  std::vector<Image> images;
  std::vector<std::vector<int>> image_index(keyframes.size(),
                                            std::vector<int>(rig.size(), -1));
  std::vector<uint32_t> image_of_node;
  std::vector<bool> excluded;  // by node
  uint32_t descriptor_bytes = 0;
  for (uint32_t k = 0; k < keyframes.size(); ++k) {
    for (const msg::CameraFeatures& cf : keyframes[k].features.cameras) {
      if (cf.camera_index >= rig.size()) {
        throw InputError("session builder: keyframe " + std::to_string(k) + " has camera_index " +
                         std::to_string(cf.camera_index) + " but the rig has " +
                         std::to_string(rig.size()) + " cameras");
      }
      if (cf.count() == 0) continue;
      if (cf.descriptors.size() != cf.count() * cf.descriptor_bytes || cf.descriptor_bytes == 0) {
        throw InputError("session builder: keyframe " + std::to_string(k) + " camera " +
                         std::to_string(cf.camera_index) + ": descriptors do not match keypoints");
      }
      if (descriptor_bytes == 0) descriptor_bytes = cf.descriptor_bytes;
      if (cf.descriptor_bytes != descriptor_bytes) {
        throw InputError("session builder: descriptors of " + std::to_string(cf.descriptor_bytes) +
                         " and " + std::to_string(descriptor_bytes) + " bytes in one session");
      }
      if (image_index[k][cf.camera_index] >= 0) {
        throw InputError("session builder: keyframe " + std::to_string(k) + " repeats camera " +
                         std::to_string(cf.camera_index));
      }
      const geometry::RigCamera& camera = rig.at(cf.camera_index);
      Image image;
      image.keyframe = k;
      image.camera = cf.camera_index;
      image.features = &cf;
      image.map_from_camera = keyframes[k].map_from_body * camera.body_from_camera;
      const Eigen::Matrix3d r = image.map_from_camera.RotationMatrix();
      image.rays_in_map.reserve(cf.count());
      for (size_t i = 0; i < cf.count(); ++i) {
        const std::optional<Eigen::Vector3d> b = camera.camera.Unproject({cf.x[i], cf.y[i]});
        image.rays_in_map.push_back(b ? Eigen::Vector3f((r * *b).cast<float>())
                                      : Eigen::Vector3f::Constant(kNaN));
      }
      image.first_node = static_cast<uint32_t>(image_of_node.size());
      const std::vector<std::vector<bool>>& exclude = keyframes[k].exclude;
      for (size_t i = 0; i < cf.count(); ++i) {
        excluded.push_back(cf.camera_index < exclude.size() && i < exclude[cf.camera_index].size() &&
                           exclude[cf.camera_index][i]);
      }
      image_index[k][cf.camera_index] = static_cast<int>(images.size());
      image_of_node.insert(image_of_node.end(), cf.count(), static_cast<uint32_t>(images.size()));
      images.push_back(std::move(image));
    }
  }

  SessionBuild build;
  // ---- pairwise matching with the epipolar gate, into tracks
  UnionFind tracks(image_of_node.size(), image_of_node);
  const double max_sin = std::sin(DegToRad(options.max_epipolar_deg));
  auto match_images = [&](const Image& a, const Image& b) {
    const std::vector<features::Match> matches = features::MatchBruteForce(
        b.features->descriptors, a.features->descriptors, descriptor_bytes, options.matching);
    const Eigen::Vector3d baseline = b.map_from_camera.translation - a.map_from_camera.translation;
    // Below a millimetre the two views are one centre: the rays themselves must agree.
    const bool same_centre = baseline.norm() < 1e-3;
    for (const features::Match& m : matches) {
      const Eigen::Vector3d ra = a.rays_in_map[m.train].cast<double>();
      const Eigen::Vector3d rb = b.rays_in_map[m.query].cast<double>();
      if (!ra.allFinite() || !rb.allFinite()) continue;
      double sin_error = 0.0;
      if (same_centre) {
        sin_error = ra.cross(rb).norm();
      } else {
        const Eigen::Vector3d normal = baseline.cross(ra);
        const double norm = normal.norm();
        if (norm < 1e-12) continue;
        sin_error = std::abs(normal.dot(rb)) / norm;
        // Both rays must point to the same side of the baseline (not diverge from each other).
        if (ra.dot(rb) < 0.0) continue;
      }
      if (sin_error > max_sin) continue;
      if (tracks.Union(a.first_node + m.train, b.first_node + m.query)) ++build.stats.matches;
    }
  };
  for (uint32_t k = 0; k < keyframes.size(); ++k) {
    for (size_t cb = 0; cb < rig.size(); ++cb) {
      const int ib = image_index[k][cb];
      if (ib < 0) continue;
      for (uint32_t back = 1; back <= static_cast<uint32_t>(options.match_window) && back <= k; ++back) {
        for (size_t ca = 0; ca < rig.size(); ++ca) {
          if (ca != cb && (!options.match_across_cameras || back > 1)) continue;
          const int ia = image_index[k - back][ca];
          if (ia >= 0) match_images(images[ia], images[ib]);
        }
      }
      if (options.match_across_cameras) {
        for (size_t ca = 0; ca < cb; ++ca) {
          const int ia = image_index[k][ca];
          if (ia >= 0) match_images(images[ia], images[ib]);
        }
      }
    }
  }

  // ---- tracks -> landmarks
  std::vector<std::vector<uint32_t>> members(image_of_node.size());
  for (uint32_t node = 0; node < image_of_node.size(); ++node) {
    members[tracks.Find(node)].push_back(node);
  }
  map::RichSessionInput& input = build.input;
  input.session.name = name;
  input.session.start_ns = keyframes.front().stamp_ns;
  input.session.end_ns = keyframes.back().stamp_ns;
  for (const Keyframe& k : keyframes) input.vertices.push_back({k.stamp_ns, k.map_from_body});

  for (std::vector<uint32_t>& track : members) {
    if (track.size() < 2) continue;
    ++build.stats.tracks;
    if (std::any_of(track.begin(), track.end(), [&](uint32_t node) { return excluded[node]; })) {
      ++build.stats.rejected_existing;
      continue;
    }
    std::vector<PointObservation> observations;
    for (uint32_t node : track) {
      const Image& image = images[image_of_node[node]];
      const uint32_t i = node - image.first_node;
      observations.push_back({&rig.at(image.camera).camera, image.map_from_camera,
                              {image.features->x[i], image.features->y[i]}});
    }
    TriangulationResult result = Triangulate(observations, options.triangulation);
    // A track that one mismatch spoils keeps its consistent part.
    while (result.status == TriangulationStatus::kReprojection && observations.size() > 2) {
      size_t worst = 0;
      double worst_error = -1.0;
      for (size_t j = 0; j < observations.size(); ++j) {
        const geometry::Projection p =
            observations[j].camera->Project(observations[j].map_from_camera.Inverse() *
                                            result.position_in_map);
        const double error = p.pixel.allFinite() ? (p.pixel - observations[j].pixel).norm()
                                                 : std::numeric_limits<double>::infinity();
        if (error > worst_error) {
          worst_error = error;
          worst = j;
        }
      }
      observations.erase(observations.begin() + static_cast<std::ptrdiff_t>(worst));
      track.erase(track.begin() + static_cast<std::ptrdiff_t>(worst));
      result = Triangulate(observations, options.triangulation);
    }
    switch (result.status) {
      case TriangulationStatus::kOk:
        break;
      case TriangulationStatus::kParallax:
        ++build.stats.rejected_parallax;
        continue;
      case TriangulationStatus::kDepth:
        ++build.stats.rejected_depth;
        continue;
      case TriangulationStatus::kReprojection:
      case TriangulationStatus::kTooFewObservations:
        ++build.stats.rejected_reprojection;
        continue;
    }
    const auto landmark_index = static_cast<uint32_t>(input.landmarks.size());
    std::vector<const uint8_t*> descriptors;
    for (uint32_t node : track) {
      const Image& image = images[image_of_node[node]];
      const uint32_t i = node - image.first_node;
      descriptors.push_back(image.features->descriptors.data() + size_t{i} * descriptor_bytes);
      map::NewObservation o;
      o.vertex = image.keyframe;
      o.camera = map::CameraIndex(static_cast<int32_t>(image.camera));
      o.keypoint = i;
      o.x = image.features->x[i];
      o.y = image.features->y[i];
      o.landmark = map::LandmarkRef::New(landmark_index);
      input.observations.push_back(o);
    }
    const uint8_t* medoid = descriptors[Medoid(descriptors, descriptor_bytes)];
    map::NewLandmark landmark;
    landmark.position_in_map = result.position_in_map;
    landmark.descriptor_count = 1;
    landmark.descriptors.assign(medoid, medoid + descriptor_bytes);
    input.landmarks.push_back(std::move(landmark));
  }
  return build;
}

std::vector<Keyframe> PosedKeyframes(const io::Sortie& sortie, KeyframePoses poses) {
  const std::string where = sortie.path.string() + ": ";
  const bool reference = poses == KeyframePoses::kReference;
  if (sortie.ground_truth.empty() && (!reference || sortie.reference.empty())) {
    throw InputError(where + "no ground truth on " + std::string(io::topics::kGroundTruthPose) +
                     (reference ? " nor reference trajectory on " + std::string(io::topics::kReferencePose) : ""));
  }
  if (!sortie.has_features) throw InputError(where + "the frames have no features (extract them first)");
  const char* what = reference && !sortie.reference.empty() ? "reference trajectory" : "ground truth";
  std::vector<Keyframe> keyframes;
  for (const io::SortieFrame& frame : sortie.frames) {
    const auto map_from_body = reference ? sortie.ReferenceAt(frame.stamp_ns) : sortie.GroundTruthAt(frame.stamp_ns);
    if (!map_from_body) {
      throw InputError(where + "frame " + std::to_string(frame.index) + " (stamp " + std::to_string(frame.stamp_ns) +
                       " ns) lies outside the " + what + "'s time span");
    }
    keyframes.push_back({frame.stamp_ns, *map_from_body, frame.features});
  }
  return keyframes;
}

}  // namespace perennial::mapping
