#include "perennial/features/sortie_features.h"

#include <string>

#include "perennial/common/error.h"
#include "perennial/common/progress.h"

namespace perennial::features {

void ExtractSortieFeatures(io::Sortie* sortie, const ExtractorOptions& options, const ProgressCallback& progress) {
  Check(sortie != nullptr, "ExtractSortieFeatures: null sortie");
  if (sortie->has_features) return;
  FeatureExtractor extractor(ForRig(options, sortie->rig.size()));
  const std::string phase = "features " + sortie->path.filename().string();
  const uint64_t total = sortie->frames.size();
  uint64_t done = 0;
  ReportProgress(progress, phase, done, total);
  for (io::SortieFrame& frame : sortie->frames) {
    frame.features = msg::FeatureFrame{};
    frame.features.header.stamp_ns = frame.stamp_ns;
    frame.features.header.frame_id = "body";
    frame.features.frame_index = frame.index;
    for (size_t i = 0; i < frame.images.size(); ++i) {
      const msg::Image& image = frame.images[i];
      const uint32_t camera = frame.image_cameras[i];
      const geometry::Camera& model = sortie->rig.at(camera).camera;
      if (static_cast<int>(image.width) != model.width() || static_cast<int>(image.height) != model.height()) {
        throw InputError(sortie->path.string() + ": frame " + std::to_string(frame.index) + ": image of camera " +
                         sortie->rig.at(camera).name + " is " + std::to_string(image.width) + "x" +
                         std::to_string(image.height) + " but its calibration is " + std::to_string(model.width()) +
                         "x" + std::to_string(model.height()));
      }
      frame.features.cameras.push_back(extractor.Extract(image, camera));
    }
    frame.images.clear();
    frame.images.shrink_to_fit();
    frame.image_cameras.clear();
    ReportProgress(progress, phase, ++done, total);
  }
  sortie->has_features = true;
}

void ExtractSortieFeatures(io::Sortie* sortie, const ExtractorOptions& options, bool show_progress) {
  ProgressPrinter printer(show_progress);
  ExtractSortieFeatures(sortie, options, printer.Callback());
}

}  // namespace perennial::features
