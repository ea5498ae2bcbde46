// SIGINT/SIGTERM: remove unfinished output folders, then exit 130/143.
//
// install_interrupt_cleanup() blocks both signals in every thread and waits
// for them in one thread of its own, where removing folders is safe (a
// signal handler could not). StagedOutput registers its temporary folder.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace bcg::tools {

/// Call once at the start of main(), before any other thread starts.
void install_interrupt_cleanup();

/// The line printed when interrupted, instead of saying unfinished output
/// was removed (bcg batch: what the study keeps). Set before threads start.
void set_interrupt_message(std::string message);

/// A folder to remove if the program is interrupted before it is released.
void remove_on_interrupt(const std::filesystem::path& dir);
void keep_on_interrupt(const std::filesystem::path& dir);

/// Runs `critical` (a rename that must not be cut in half) with the cleanup
/// held off, then forgets `dir`, whether `critical` returns or throws.
void finish_uninterrupted(const std::filesystem::path& dir, const std::function<void()>& critical);

/// Runs `critical` (a database transaction) with the exit on a signal held off until it ends.
void run_uninterrupted(const std::function<void()>& critical);

}  // namespace bcg::tools
