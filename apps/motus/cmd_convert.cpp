// motus convert IN OUT.bvh: motion in any supported format onto the canonical skeleton, as BVH.
#include <filesystem>

#include "cli.h"
#include "runtime/error.h"
#include "runtime/motion/bvh.h"

namespace {

struct ConvertParams {
  std::string in, out;
  std::string up = "y";
};

motus::cli::Command convert_cmd("convert", [](CLI::App& app) {
  auto p = std::make_shared<ConvertParams>();
  app.description("Convert motion (BVH, any skeleton) to canonical-skeleton BVH");
  app.add_option("input", p->in, "input motion file (.bvh)")->required();
  app.add_option("output", p->out, "output .bvh")->required();
  app.add_option("--up", p->up, "the input's up axis: y or z")->capture_default_str()->check(CLI::IsMember({"y", "z"}));
  return [p]() {
    std::string ext = std::filesystem::path(p->in).extension().string();
    if (ext == ".npz" || ext == ".npy")
      throw motus::InputError(p->in, "SMPL-X .npz and ZEGGS .npy are read by the Python side: run "
                                     "`python -m motus_train.data convert " + p->in + " " + p->out + "`");
    if (ext != ".bvh") throw motus::InputError(p->in, "unknown motion format \"" + ext + "\" (expected .bvh)");
    if (std::filesystem::path(p->out).extension() != ".bvh")
      throw motus::InputError(p->out, "output must be a .bvh file");
    motus::ConvertOptions opt;
    opt.up_axis = p->up == "z" ? 2 : 1;
    motus::MotionClip clip = motus::read_bvh(p->in, opt);
    motus::write_bvh(clip, p->out);
    std::printf("%s: %d frames at %g fps -> %s\n", p->in.c_str(), clip.frames(), clip.fps, p->out.c_str());
    return 0;
  };
});

}  // namespace
