// Test helper: a WindowModel that wraps another (the real engine, usually) and forwards what it
// does not change, so a test model overrides only generate().
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "runtime/stream/scheduler_model.h"

namespace motus::test {

class WrappedModel : public WindowModel {
 public:
  explicit WrappedModel(std::unique_ptr<WindowModel> inner) : inner_(std::move(inner)) {}
  int rep_dim() const override { return inner_->rep_dim(); }
  const std::vector<std::string>& emotions() const override { return inner_->emotions(); }
  const std::vector<std::string>& identities() const override { return inner_->identities(); }

 protected:
  std::unique_ptr<WindowModel> inner_;
};

}  // namespace motus::test
