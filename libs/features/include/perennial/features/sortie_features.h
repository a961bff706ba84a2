#pragma once
// Features for a sortie read from images (io::ReadSortie of a recording without /features): one
// FeatureFrame per frame with the CameraFeatures of each of its images, camera_index = the rig
// index of the image's camera, as the simulator and the camera front-end write them.
#include "perennial/common/progress.h"
#include "perennial/features/extractor.h"
#include "perennial/io/sortie.h"

namespace perennial::features {

// Extracts the features of every frame of `sortie` that has images and releases the images; a
// sortie that came with /features is left as it is. Reports one step, "features <file>", in frames.
// Throws InputError (naming the frame) when an image does not validate, and when an image's size
// differs from its camera's calibration (the features would be in another pixel frame).
void ExtractSortieFeatures(io::Sortie* sortie, const ExtractorOptions& options, const ProgressCallback& progress);

// The same, its progress shown on stderr when `show_progress` (for the tools that pass a flag).
void ExtractSortieFeatures(io::Sortie* sortie, const ExtractorOptions& options = {}, bool show_progress = true);

}  // namespace perennial::features
