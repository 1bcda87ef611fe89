# SPDX-License-Identifier: Apache-2.0
# SocketCAN backend tests. Built, but deliberately not registered with add_test(): they need a
# kernel with AF_CAN and vcan0/vcan1/vcan2, which the host does not have. They run inside a
# throwaway VM:  scripts/vm/socketcan-vm.sh <build-dir>
# The binary is placed at <build-dir>/tests/can/test_socketcan wherever this file is include()d,
# because that is where the VM script looks for it.
find_package(GTest REQUIRED)  # harmless when the includer already did
find_package(Threads REQUIRED)
add_executable(test_socketcan ${CMAKE_CURRENT_LIST_DIR}/test_socketcan.cpp)
target_link_libraries(test_socketcan PRIVATE cdli_canport GTest::gtest_main Threads::Threads)
target_compile_features(test_socketcan PRIVATE cxx_std_17)
set_target_properties(test_socketcan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/can)
