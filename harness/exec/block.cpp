#include "harness/exec/block.hpp"

#include "harness/util/error.hpp"

namespace adequa {

bool BlockContext::has_input(std::string_view port) const {
  for (const auto& p : inputs_)
    if (p.name == port) return true;
  return false;
}

const Buffer& BlockContext::input(std::string_view port) const {
  for (const auto& p : inputs_)
    if (p.name == port) return *p.buffer;
  throw std::logic_error("block " + spec_->id + " reads input port \"" + std::string(port) + "\" that no edge feeds");
}

Buffer& BlockContext::output(std::string_view port, std::size_t bytes) {
  for (auto& p : outputs_)
    if (p.name == port) {
      unit_->memory().allocate(*p.buffer, bytes);
      return *p.buffer;
    }
  throw std::logic_error("block " + spec_->id + " writes output port \"" + std::string(port) + "\" that is not declared");
}

}  // namespace adequa
