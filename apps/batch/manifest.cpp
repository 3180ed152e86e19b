#include "apps/batch/manifest.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "runtime/error.h"

namespace fs = std::filesystem;

namespace motus::batch {

namespace {

const std::set<std::string> kColumns = {"audio", "id", "emotion", "identity", "seed", "steps",
                                        "guidance", "smooth", "outputs", "avatar"};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

std::string resolve(const std::string& p, const std::string& base_dir) {
  if (p.empty() || fs::path(p).is_absolute() || base_dir.empty()) return p;
  return (fs::path(base_dir) / p).lexically_normal().string();
}

template <class T>
T parse_number(const std::string& text, const std::string& what) {
  std::istringstream in(text);
  T v{};
  in >> v;
  if (!in || !(in >> std::ws).eof()) throw InputError(what, "'" + text + "' is not a number");
  return v;
}

// Sets one field from its text (CSV cells, and JSON values written as strings).
void set_field(BatchItem& it, const std::string& key, const std::string& value, const std::string& base_dir) {
  if (key == "audio") it.audio = resolve(value, base_dir);
  else if (key == "id") it.id = value;
  else if (key == "emotion") it.emotion = value;
  else if (key == "identity") it.identity = value;
  else if (key == "seed") it.seed = parse_number<uint64_t>(value, "seed");
  else if (key == "steps") it.steps = parse_number<int>(value, "steps");
  else if (key == "guidance") it.guidance = parse_number<float>(value, "guidance");
  else if (key == "smooth") it.smooth = parse_number<double>(value, "smooth");
  else if (key == "outputs") it.outputs = parse_outputs(value, "outputs");
  else if (key == "avatar") it.avatar = resolve(value, base_dir);
  else throw InputError(key, "not a manifest column (" + std::to_string(kColumns.size()) + " are: audio, id, emotion, identity, seed, steps, guidance, smooth, outputs, avatar)");
}

// Fills the id and checks what needs no model: an item with an error is never rendered.
void finish_item(BatchItem& it) {
  if (!it.error.empty()) return;
  if (it.audio.empty()) {
    it.error = "no audio";
    return;
  }
  if (it.id.empty()) it.id = fs::path(it.audio).stem().string();
  if (it.id.empty() || it.id == "." || it.id == ".." || it.id.find_first_of("/\\") != std::string::npos ||
      it.id[0] == '.')
    it.error = "id '" + it.id + "' is not a file name";
}

// RFC 4180 fields of one record; a quoted field may hold commas, quotes ("") and newlines.
bool read_csv_record(std::istream& in, std::vector<std::string>& fields, int& line) {
  fields.clear();
  std::string field;
  bool quoted = false, any = false;
  char c;
  while (in.get(c)) {
    any = true;
    if (quoted) {
      if (c == '"') {
        if (in.peek() == '"') field += static_cast<char>(in.get());
        else quoted = false;
      } else {
        if (c == '\n') ++line;
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.push_back(field);
      field.clear();
    } else if (c == '\n') {
      ++line;
      break;
    } else if (c != '\r') {
      field += c;
    }
  }
  if (!any) return false;
  fields.push_back(field);
  return true;
}

std::vector<BatchItem> read_csv(std::istream& in, const std::string& path, const std::string& base) {
  std::vector<std::string> header, row;
  int line = 0;
  while (read_csv_record(in, header, line))
    if (!(header.size() == 1 && trim(header[0]).empty())) break;
  if (header.empty() || (header.size() == 1 && trim(header[0]).empty())) throw InputError(path, "empty manifest");
  for (auto& h : header) {
    h = trim(h);
    if (!h.empty() && static_cast<unsigned char>(h[0]) == 0xEF && h.rfind("\xEF\xBB\xBF", 0) == 0) h = h.substr(3);  // BOM
    if (!kColumns.count(h))
      throw InputError(path, "line 1: '" + h + "' is not a manifest column (audio, id, emotion, identity, seed, steps, guidance, smooth, outputs, avatar)");
  }
  if (std::find(header.begin(), header.end(), "audio") == header.end())
    throw InputError(path, "line 1: no 'audio' column (the header row names the columns)");
  std::vector<BatchItem> items;
  int at = line;
  while (read_csv_record(in, row, line)) {
    const int this_line = at + 1;
    at = line;
    if (row.size() == 1 && trim(row[0]).empty()) continue;
    BatchItem it;
    it.line = this_line;
    try {
      if (row.size() > header.size())
        throw InputError("", std::to_string(row.size()) + " fields, the header has " + std::to_string(header.size()));
      for (size_t i = 0; i < row.size(); ++i) {
        const std::string v = trim(row[i]);
        if (!v.empty()) set_field(it, header[i], v, base);
      }
    } catch (const UserError& e) {
      it.error = e.what();
    }
    finish_item(it);
    items.push_back(std::move(it));
  }
  return items;
}

}  // namespace

std::vector<std::string> parse_outputs(const std::string& text, const std::string& what) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    std::string k = trim(cur);
    std::transform(k.begin(), k.end(), k.begin(), ::tolower);
    if (!k.empty()) {
      if (k != "bvh" && k != "npz" && k != "mp4") throw InputError(what, "'" + k + "' is not an output (bvh, npz, mp4)");
      if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
    }
    cur.clear();
  };
  for (char c : text) {
    if (c == ';' || c == ',' || c == ' ' || c == '|') flush();
    else cur += c;
  }
  flush();
  if (out.empty()) throw InputError(what, "names no output (bvh, npz, mp4)");
  return out;
}

BatchItem item_from_json(const std::string& json_text, const std::string& base_dir, int line) {
  BatchItem it;
  it.line = line;
  try {
    const nlohmann::json j = nlohmann::json::parse(json_text);
    if (!j.is_object()) throw InputError("", "not a JSON object");
    for (const auto& [key, v] : j.items()) {
      if (!kColumns.count(key)) throw InputError(key, "not a manifest key (audio, id, emotion, identity, seed, steps, guidance, smooth, outputs, avatar)");
      if (v.is_null()) continue;
      if (key == "outputs" && v.is_array()) {
        std::string joined;
        for (const auto& o : v) {
          if (!o.is_string()) throw InputError("outputs", "entries must be strings");
          joined += o.get<std::string>() + ";";
        }
        it.outputs = parse_outputs(joined, "outputs");
      } else if (v.is_string()) {
        set_field(it, key, v.get<std::string>(), base_dir);
      } else if (v.is_number() || v.is_boolean()) {
        if (key == "seed" && !(v.is_number_unsigned() || (v.is_number_integer() && v.get<int64_t>() >= 0)))
          throw InputError("seed", v.dump() + " is not a non-negative integer");
        if (key == "steps" && !v.is_number_integer()) throw InputError("steps", v.dump() + " is not an integer");
        set_field(it, key, v.dump(), base_dir);
      } else {
        throw InputError(key, "must be a string or a number");
      }
    }
  } catch (const nlohmann::json::exception& e) {
    it.error = std::string("not valid JSON (") + e.what() + ")";
  } catch (const UserError& e) {
    it.error = e.what();
  }
  finish_item(it);
  return it;
}

void mark_duplicate_ids(std::vector<BatchItem>& items) {
  std::vector<std::pair<std::string, int>> seen;
  for (BatchItem& it : items) {
    if (!it.error.empty()) continue;
    auto f = std::find_if(seen.begin(), seen.end(), [&](const auto& s) { return s.first == it.id; });
    if (f != seen.end()) it.error = "duplicate id '" + it.id + "' (line " + std::to_string(f->second) + " has it)";
    else seen.emplace_back(it.id, it.line);
  }
}

std::vector<BatchItem> read_manifest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!fs::is_regular_file(path) || !in) throw InputError(path, "cannot read the manifest (no such file?)");
  const std::string base = fs::path(path).parent_path().string();
  const std::string ext = fs::path(path).extension().string();
  bool jsonl = ext == ".jsonl" || ext == ".ndjson";
  if (ext != ".csv" && !jsonl) {  // told apart by the first line that is not blank or a # comment
    std::string l;
    while (std::getline(in, l)) {
      const std::string t = trim(l);
      if (t.empty() || t[0] == '#') continue;
      jsonl = t[0] == '{';
      break;
    }
    in.clear();
    in.seekg(0);
  }
  std::vector<BatchItem> items;
  if (jsonl) {
    std::string text;
    int line = 0;
    while (std::getline(in, text)) {
      ++line;
      const std::string t = trim(text);
      if (t.empty() || t[0] == '#') continue;
      BatchItem it = item_from_json(t, base, line);
      // A key that is not a column is a manifest-wide mistake, as in a CSV header.
      if (it.error.find("not a manifest key") != std::string::npos)
        throw InputError(path, "line " + std::to_string(line) + ": " + it.error);
      items.push_back(std::move(it));
    }
  } else {
    items = read_csv(in, path, base);
  }
  if (items.empty()) throw InputError(path, "empty manifest (no items)");
  mark_duplicate_ids(items);
  return items;
}

}  // namespace motus::batch
