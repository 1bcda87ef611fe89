# SPDX-License-Identifier: Apache-2.0
# cdli_dds: the live system's topics (host/idl/Machine.idl), their QoS table and a DDS node.
find_package(CycloneDDS 0.10 REQUIRED)
idlc_generate(TARGET cdli_machine_idl FILES ${CMAKE_SOURCE_DIR}/host/idl/Machine.idl WARNINGS no-implicit-extensibility)
find_package(OpenSSL REQUIRED)
add_library(cdli_dds STATIC src/node.cpp src/authority.cpp)
target_include_directories(cdli_dds PUBLIC include)
# idlc's generated Machine.h as a system header: not ours to lint.
target_include_directories(cdli_dds SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(cdli_dds PUBLIC cdli_machine_idl CycloneDDS::ddsc PRIVATE OpenSSL::Crypto)
cdli_host(cdli_dds)
# The machine's partition set-up alone (header only), for the contact topics in host/haptics too.
add_library(cdli_dds_partition INTERFACE)
target_include_directories(cdli_dds_partition INTERFACE include)
target_link_libraries(cdli_dds_partition INTERFACE CycloneDDS::ddsc)
