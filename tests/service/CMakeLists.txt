# The service framework's DDS-free pieces: a pool of instances sharing vehicles (service/pool.h).
perennial_add_test(service_pool SOURCES pool_test.cc LINK perennial::service LABELS service)
