// How long the voice has been talking and how long quiet, stepped with the stream's clock: what
// the face's animators (blinks, gaze) time their pauses and phrase starts by. Talking time runs
// while the voice is loud and is forgotten after a pause longer than the animator's own; quiet
// time restarts with any speech. The values before the latest step tell a pause's onset.
#pragma once

namespace motus {

struct TalkTimes {
  double quiet = 10, talk = 0;            // seconds, now
  double was_quiet = 10, was_talking = 0;  // before the latest step

  void step(double dt, bool talking, double pause_forgets) {
    was_quiet = quiet;
    was_talking = talk;
    if (talking) {
      talk += dt;
      quiet = 0;
    } else {
      quiet += dt;
      if (quiet > pause_forgets) talk = 0;
    }
  }
  // The quiet time just passed `seconds` on this step.
  bool pause_reached(double seconds) const { return was_quiet <= seconds && quiet > seconds; }
};

}  // namespace motus
