#pragma once
// Write-then-rename, so that a failed command never leaves a half-written output behind.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace partface {

// A temporary path beside `target` that keeps its extension (writers pick the format by it).
std::filesystem::path temporary_sibling(const std::filesystem::path& target);

// Calls write(tmp) and renames tmp onto target. On any exception the temporary file is removed and the
// exception propagates. A missing folder is created (the rule for every output); throws partface::Error if it
// cannot be created or written. Stale temporaries of target from killed runs are removed first.
void write_atomically(const std::filesystem::path& target,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

// Temporaries are named ".STEM.tmpPID_N.EXT" after the process that writes them. Removes those of `target`
// left by processes that no longer run (a killed run of the same output).
void remove_stale_temporaries(const std::filesystem::path& target);

// Whether process `pid` runs (a zombie, killed but not yet reaped, does not).
bool process_running(long pid);

// The PID in name = prefix + PID + suffix or prefix + PID_N + suffix, if the name has that form.
std::optional<long> temporary_owner(const std::string& name, const std::string& prefix,
                                    const std::string& suffix);

// Writes text to target atomically.
void write_text_atomically(const std::filesystem::path& target, const std::string& text);

// Reads a whole text file; throws "FILE: cannot be read" when missing or unreadable.
std::string read_text(const std::filesystem::path& file);

// A command's file arguments by role ("--face", "--out"): empty paths are skipped.
using NamedPaths = std::vector<std::pair<std::string, std::filesystem::path>>;
// Refuses (throws "OUT: ...") an output that is one of the inputs (the same file, also through a symbolic or
// hard link) and two outputs that are one file, before any work, so that no command writes over its input.
void refuse_overwriting_inputs(const NamedPaths& inputs, const NamedPaths& outputs);

// Checks that `dir` exists or can be created and is writable; throws otherwise.
void ensure_writable_dir(const std::filesystem::path& dir);

}  // namespace partface
