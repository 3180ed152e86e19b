// A progress line for CLI work that takes more than a few seconds: "render: model 41 % (7.4 of
// 18.0 s), ~3 s left". Quiet for the first seconds (short jobs print nothing); on a terminal it
// redraws one line on stderr, otherwise (a log file, CI) it writes a new line every 10 s.
#pragma once
#include <chrono>
#include <string>

namespace motus::cli {

// The global `--progress` option. kAuto: quiet for the first seconds, as above. kAlways: a line
// from the first update (scripts and tests that want the lines whatever the machine's speed).
// kNever: no progress lines at all (logs kept for diffing).
enum class ProgressMode { kAuto, kAlways, kNever };
void set_progress_mode(ProgressMode m);

class ProgressLine {
 public:
  // `what`: "render: model"; `unit`: what done/total count ("s", "frames").
  ProgressLine(std::string what, double total, std::string unit, double quiet_seconds = 2.0);
  ~ProgressLine();  // ends the line if one was drawn
  void update(double done);
  void finish();

 private:
  void draw(double done, bool final);
  std::string what_, unit_;
  double total_, quiet_;
  std::chrono::steady_clock::time_point start_, last_;
  bool tty_, drawn_ = false, finished_ = false;
};

}  // namespace motus::cli
