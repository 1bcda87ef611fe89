# SPDX-License-Identifier: Apache-2.0
if(CDLI_FUZZ)
  add_executable(fuzz_frame_decoder fuzz_frame_decoder.cpp)
  target_link_libraries(fuzz_frame_decoder PRIVATE cdli_cantool)
  target_compile_options(fuzz_frame_decoder PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_frame_decoder PRIVATE -fsanitize=fuzzer)
  cdli_host(fuzz_frame_decoder)
endif()
