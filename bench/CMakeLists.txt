# Benchmarks: plain timed programs that print Markdown rows for bench/RESULTS.md.
add_executable(bench_decompose bench_decompose.cpp)
target_link_libraries(bench_decompose PRIVATE caustic::core OpenMP::OpenMP_CXX)
