//! Giving memory freed by a reload back to the system, so a month of hot reloads keeps the
//! resident size flat.
//!
//! A reload decodes pictures and prepares a scene on the watcher thread, and the scene it
//! replaces is freed on the producer thread a frame later. glibc's allocator keeps freed
//! memory in the arena of the thread that allocated it and returns only the top of the
//! main arena by itself, so each reload leaves a few megabytes resident that the next one
//! may or may not reuse: the resident size wanders with the reload history although
//! nothing leaks. `malloc_trim` releases every arena's free pages.

/// Returns the allocator's free pages to the system (glibc); nothing elsewhere. Costs up
/// to a few milliseconds: call it off the frame path, after a reload has settled.
pub fn return_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only walks the allocator's own free lists; any pad is valid.
    unsafe {
        libc::malloc_trim(0);
    }
}
