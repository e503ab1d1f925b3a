#pragma once
// How long steps report how far they have got, without knowing who listens.

#include <functional>
#include <string_view>

namespace caustic {

// `stage` names the step ("sampling", "ccvt", "em"); `fraction` is in [0, 1].
using Progress = std::function<void(std::string_view stage, double fraction)>;

}  // namespace caustic
