#pragma once
// Reads a drive configuration file (hal/include/spb/hal/canopen/drive_config.hpp: a CiA 306
// DCF subset) for `spb run --drive-config` and `spb virtual-arm --drive-config`. The parsing
// is hal's; this reads the file, once, before anything runs.

#include <string>

#include "spb/hal/canopen/drive_config.hpp"

namespace spb::app {

/// Loads and parses `path` into `out`. False with `error` = "PATH:LINE: what is wrong" (or
/// "PATH: ..." for the file as a whole: unreadable, too large, a required entry missing).
bool load_drive_config(const std::string& path, hal::canopen::DriveConfigFile& out, std::string& error);

}  // namespace spb::app
