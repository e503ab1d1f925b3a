#pragma once
// Numbers as people read them in logs, tables and reports.

#include <string>

namespace caustic {

// A duration as h:mm:ss, rounded to the second ("1:02:03"); negative: 0:00:00.
std::string hms(double seconds);

}  // namespace caustic
