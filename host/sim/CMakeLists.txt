# SPDX-License-Identifier: Apache-2.0
# The mechanism in software: platforms, cables, reels and sensors.
add_library(cdli_sim STATIC src/machine_plant.cpp src/gait_source.cpp src/walker.cpp)
target_include_directories(cdli_sim PUBLIC include)
target_link_libraries(cdli_sim PUBLIC cdli_mechanics cdli_plant cdli_haptics)
cdli_host(cdli_sim)
