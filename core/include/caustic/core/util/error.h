#pragma once
// Errors that come from outside the program.

#include <stdexcept>

namespace caustic {

// Bad input: a file, a flag or a value the user gave us. The message names the
// file or the value and says what was expected, in one line; the command prints
// it and exits non-zero. Invariant violations inside the program are assertions.
class InputError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

}  // namespace caustic
