// For C++ front ends inside this repository that hold a loaded Model and want a C-ABI stream on it
// (the Python package's motus.Stream): wraps the model in a motus_model handle without loading it
// again, so the stream shares its packed weights. Not part of the public ABI (not exported).
#pragma once
#include <memory>

#include "include/motus.h"

namespace motus {
class Model;
namespace capi {
// A new reference: free it with motus_model_free (streams keep their own).
motus_model* wrap_model(std::shared_ptr<const Model> model);
}  // namespace capi
}  // namespace motus
