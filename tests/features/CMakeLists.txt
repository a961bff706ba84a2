# Unit tests of libs/features; the real-data ones skip (with a message) without the shared data.
perennial_add_test(features_extractor SOURCES extractor_test.cc
                   LINK perennial::features perennial::io perennial::eval yaml-cpp LABELS features)
perennial_add_test(features_matching SOURCES matching_test.cc
                   LINK perennial::features LABELS features)
perennial_add_test(features_guided SOURCES guided_matching_test.cc
                   LINK perennial::features LABELS features)
