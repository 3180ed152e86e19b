// Placeholder translation unit for a module that has no sources yet.
namespace motus { [[maybe_unused]] static int empty_module_; }
