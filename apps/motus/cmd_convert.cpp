// motus convert IN OUT.bvh: motion in any supported format (BVH on any skeleton, BEAT2/AMASS
// SMPL-X .npz, ZEGGS 9-joint .npy) onto the canonical skeleton, as BVH.
#include <filesystem>

#include "checks.h"
#include "cli.h"
#include "runtime/error.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/capture_import.h"

namespace {

struct ConvertParams {
  std::string in, out;
  std::string up = "y";
};

motus::cli::Command convert_cmd("convert", [](CLI::App& app) {
  auto p = std::make_shared<ConvertParams>();
  app.description("Convert motion (BVH on any skeleton, SMPL-X .npz, ZEGGS 9-joint .npy) to canonical-skeleton BVH");
  app.add_option("input", p->in, "input motion file (.bvh, .npz SMPL-X, .npy ZEGGS 9-joint)")->required();
  app.add_option("output", p->out, "output .bvh")->required();
  app.add_option("--up", p->up, "a BVH input's up axis: y or z (.npz/.npy find theirs)")
      ->capture_default_str()
      ->check(CLI::IsMember({"y", "z"}));
  return [p]() {
    if (!std::filesystem::exists(p->in)) throw motus::InputError(p->in, "no such file");
    if (std::filesystem::path(p->out).extension() != ".bvh")
      throw motus::InputError(p->out, "output must be a .bvh file");
    motus::cli::check_output_file(p->out, "output");
    motus::ConvertOptions opt;
    opt.up_axis = p->up == "z" ? 2 : 1;
    motus::MotionClip clip = motus::read_motion_file(p->in, opt);
    motus::write_bvh(clip, p->out);
    std::printf("%s: %d frames at %g fps -> %s\n", p->in.c_str(), clip.frames(), clip.fps, p->out.c_str());
    return 0;
  };
});

}  // namespace
