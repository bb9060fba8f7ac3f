#pragma once
// Write-then-rename, so that a failed command never leaves a half-written output behind.
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace partface::io {

// A temporary path beside `target` that keeps its extension (writers pick the format by it).
std::filesystem::path temporary_sibling(const std::filesystem::path& target);

// Calls write(tmp) and renames tmp onto target. On any exception the temporary file is removed and the
// exception propagates. A missing folder is created (the rule for every output); throws partface::Error if it
// cannot be created or written. Stale temporaries of target from killed runs are removed first.
void write_atomically(const std::filesystem::path& target,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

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

}  // namespace partface::io
