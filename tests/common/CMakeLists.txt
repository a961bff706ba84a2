# libs/common: a pool of instances sharing keys by rendezvous hashing (common/pool.h).
perennial_add_test(common_pool SOURCES pool_test.cc LINK perennial::common LABELS common)
