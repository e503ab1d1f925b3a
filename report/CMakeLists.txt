# report: what people look at. SVG line plots with real axes, colour scales, the
# surface as a shaded relief and a height map, and the self-contained HTML page
# that `caustic run` writes (OUTDIR/index.html). Uses only core's images and Surface.
file(GLOB REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(caustic_report STATIC ${REPORT_SOURCES})
add_library(caustic::report ALIAS caustic_report)
target_include_directories(caustic_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                          PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(caustic_report PUBLIC caustic::core)
