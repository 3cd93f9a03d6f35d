#include "harness/util/error.hpp"

namespace adequa {

InputError::InputError(const std::string& where, const std::string& found, const std::string& expected)
    : std::runtime_error(where + ": found " + found + ", expected " + expected) {}

InputError::InputError(const std::string& message) : std::runtime_error(message) {}

}  // namespace adequa
