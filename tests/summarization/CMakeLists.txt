perennial_add_test(summarization SOURCES summarization_test.cc LINK perennial::summarization
                   LABELS summarization)
perennial_add_test(summarization_store SOURCES summarization_store_test.cc
                   LINK perennial::summarization LABELS summarization)
perennial_add_test(summarization_cli SOURCES summarization_cli_test.cc
                   LINK perennial::summarization nlohmann_json::nlohmann_json LABELS summarization)
# The CLI test drives the real binary.
add_dependencies(test_summarization_cli perennial)
perennial_add_test(summarization_blocks SOURCES summarization_blocks_test.cc LINK perennial::summarization
                   LABELS summarization)
