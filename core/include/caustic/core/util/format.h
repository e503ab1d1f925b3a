#pragma once
// Numbers as people and machines read them in logs, tables, reports and
// programs: one spelling of each, so that the same figure reads the same
// everywhere.

#include <string>

namespace caustic {

// `v` with `decimals` digits after the point ("2.50").
std::string fixed(double v, int decimals);

// `v` to `decimals` digits, trailing zeros and a bare point dropped, and never
// "-0": 2.50 -> "2.5", 3.0 -> "3".
std::string trimmedFixed(double v, int decimals);

// printf's %g: six significant digits, fixed or scientific, whichever is
// shorter ("0.1", "250", "1e-07").
std::string general(double v);

// A duration as h:mm:ss, rounded to the second ("1:02:03"); negative: 0:00:00.
std::string hms(double seconds);

}  // namespace caustic
