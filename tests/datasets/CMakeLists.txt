perennial_add_test(datasets_dataset SOURCES dataset_test.cc
                   LINK perennial::datasets opencv_core opencv_imgcodecs)
