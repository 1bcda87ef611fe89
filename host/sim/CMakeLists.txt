# SPDX-License-Identifier: Apache-2.0
# The mechanism in software: platforms, cables, reels and sensors.
add_library(cdli_sim STATIC src/machine_plant.cpp src/gait_source.cpp src/walker.cpp)
target_include_directories(cdli_sim PUBLIC include)
target_link_libraries(cdli_sim PUBLIC cdli_mechanics cdli_plant cdli_haptics)
cdli_host(cdli_sim)

# cdli-walker-plot: the walker's figures in docs/gait.md.
if(TARGET cdli_plot)
  add_executable(cdli-walker-plot tools/cdli_walker_plot.cpp)
  target_link_libraries(cdli-walker-plot PRIVATE cdli_sim cdli_plot)
  target_compile_definitions(cdli-walker-plot PRIVATE
    CDLI_GAIT_FILE="${CMAKE_SOURCE_DIR}/../shared/data/gait/opensim_subject01_walk_grf.mot")
  cdli_host(cdli-walker-plot)
endif()
