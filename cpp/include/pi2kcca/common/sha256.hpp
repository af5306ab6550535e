#pragma once
// SHA-256 (FIPS 180-4), for the digests the run records hold: `task_sha256` of a run record is
// the SHA-256 of the task's TOML text, as the Python package computes it (TaskSource.sha256),
// so that a run folder written by the C++ demo names its task the same way.

#include <string>
#include <string_view>

namespace pi2kcca {

/// The SHA-256 digest of `bytes` as 64 lower-case hexadecimal digits (what Python's
/// hashlib.sha256(bytes).hexdigest() gives).
std::string sha256_hex(std::string_view bytes);

}  // namespace pi2kcca
