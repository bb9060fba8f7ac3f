#pragma once
// A window's key table: one list drives both the key dispatch and the help text (the view and the
// annotation windows each hold one).
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace partface::viewer {

template <class App>
struct KeyBinding {
  std::vector<std::string> keys;  // VTK key symbols
  const char* label;              // as the help shows the keys
  const char* help;
  void (*action)(App& app);  // nullptr: handled by VTK (q quits)
};

// The binding with an action for this key symbol, or nullptr.
template <class App>
const KeyBinding<App>* find_binding(const std::vector<KeyBinding<App>>& table, const std::string& key) {
  for (const auto& b : table)
    if (b.action && std::find(b.keys.begin(), b.keys.end(), key) != b.keys.end()) return &b;
  return nullptr;
}

// The title line, then one line per binding: its label padded to label_width, its help.
template <class App>
std::string key_help(const std::string& title, const std::vector<KeyBinding<App>>& table, int label_width) {
  std::string out = title + "\n";
  for (const auto& b : table) {
    char line[256];
    std::snprintf(line, sizeof line, "  %-*s %s\n", label_width, b.label, b.help);
    out += line;
  }
  return out;
}

}  // namespace partface::viewer
