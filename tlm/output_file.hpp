#pragma once
// Output files that appear whole: each is written under a temporary name beside its final one
// (NAME.tmp, in the same folder so the rename is atomic) and renamed when complete. A reader
// (a dashboard tailing a sweep, a second process) sees either no file or the whole file; a run
// killed mid-write leaves only NAME.tmp (docs/reliability.md, Outputs are safe to share).
#include <filesystem>
#include <string_view>

namespace tlm {

// The name a file is written under before publish(): `final` with ".tmp" appended.
std::filesystem::path partial_name(const std::filesystem::path& final);

// Renames `partial` to `final` (replacing it). Throws std::runtime_error naming both and the
// reason.
void publish(const std::filesystem::path& partial, const std::filesystem::path& final);

// Writes `content` to partial_name(path), then publishes it. Throws std::runtime_error naming
// the file and the reason (cannot create, write error, cannot rename).
void write_file_whole(const std::filesystem::path& path, std::string_view content);

}  // namespace tlm
