#pragma once
// Parsing of the command line's comma-separated numbers ("X,Y", "A,B,C").

#include <Eigen/Core>
#include <string>
#include <vector>

namespace caustic::cli {

// Exactly `count` finite numbers separated by commas; throws InputError naming
// `flag` and the text otherwise.
std::vector<double> parseNumbers(const std::string& text, std::size_t count, const std::string& flag);

}  // namespace caustic::cli
