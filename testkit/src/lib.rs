//! Dev-only helpers for `inbetween`'s tests, benches and fuzz targets: where the shared test
//! data lives, temporary folders, commands that must succeed, hand-built PNGs and FIFOs.
//!
//! A crate of its own (a dev-dependency) rather than a module of the library, so nothing here
//! ships in the program, and rather than `tests/common/`, so the library's own unit tests and
//! the benches share the one copy with the integration tests.
//!
//! Tests that read `../shared/data` call [`shared_data`]: on a user's fresh clone the folder
//! is absent and the test skips with a printed reason; in CI (`CI=true`) the folder is always
//! there, so its absence is a wrong path and a failure.

#![warn(missing_docs)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The root of the `inbetween` project, the folder this crate's folder sits in.
fn project_root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The `../shared/data` folder relative to the project root, or `None` (after printing why)
/// when it is absent outside CI. Panics in CI when it is absent: a skip there hides a bug.
pub fn shared_data() -> Option<PathBuf> {
    let dir = project_root().join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!(
            "CI=true but the shared test data is missing at {}",
            dir.display()
        );
    }
    eprintln!(
        "skipping: shared test data not found at {} (only CI and developer machines have it)",
        dir.display()
    );
    None
}

/// Whether every command in `tools` is on `PATH`. Outside CI a missing one skips the test
/// (after printing which and how to install them); under `CI=true`, where `.ci/run`
/// installs them all, a missing one is a failure, because a skip there hides a broken setup.
pub fn tools_or_skip(tools: &[&str]) -> bool {
    let missing: Vec<&str> = tools.iter().copied().filter(|t| !on_path(t)).collect();
    if missing.is_empty() {
        return true;
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but {missing:?} are not installed (.ci/run installs them)");
    }
    eprintln!(
        "skipping: {missing:?} not installed (apt-get install xvfb xauth imagemagick ffmpeg xdotool)"
    );
    false
}

/// One X server at a time per test program: on a loaded host two window tests at once
/// slow each other's window to a frame per input step. Hold it while an X server runs.
pub fn x_server_lock() -> std::sync::MutexGuard<'static, ()> {
    static X_SERVER: std::sync::Mutex<()> = std::sync::Mutex::new(());
    X_SERVER.lock().unwrap_or_else(|e| e.into_inner())
}

/// An Xvfb server of the test's own, stopped (and waited for) when dropped, so a failing
/// test leaks no server. Xvfb picks a free display number itself and says which once it
/// accepts clients (`-displayfd`): no number is guessed from lock files (as `xvfb-run -a`
/// does, racing every other test program on the host that starts from :99) and no sleep
/// stands in for readiness. It never resets (`-noreset`): by default an X server resets when
/// its last client leaves, and a client connecting during that reset (the player right after
/// a script's `xdotool search`) fails to open the display.
pub struct XServer {
    server: std::process::Child,
    display: String,
}

impl XServer {
    /// Starts Xvfb with one screen (`1280x720x24` and the like) and waits until it accepts
    /// clients, however slowly a loaded host starts it. A server that came up without its
    /// socket file (Xvfb carries on when a stale `/tmp/.X11-unix/X<n>` of a dead server is in
    /// the way, and clients then cannot connect) is set aside, still holding its number so the
    /// next one picks another, and stopped once a good one runs.
    pub fn start(screen: &str) -> XServer {
        let mut set_aside = Vec::new();
        for _ in 0..8 {
            let (server, number) = Self::spawn(screen);
            let socket = format!("/tmp/.X11-unix/X{number}");
            let reachable = std::os::unix::net::UnixStream::connect(&socket).is_ok();
            let server = XServer {
                server,
                display: format!(":{number}"),
            };
            if reachable {
                return server;
            }
            set_aside.push(server);
        }
        panic!("Xvfb started 8 times but no server took its socket file under /tmp/.X11-unix");
    }

    /// Spawns one Xvfb and returns it with the display number it reports once it runs.
    fn spawn(screen: &str) -> (std::process::Child, String) {
        use std::io::BufRead;
        let mut server = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                screen,
                "-nolisten",
                "tcp",
                "-noreset",
            ])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("Xvfb starts");
        let mut number = String::new();
        let read = std::io::BufReader::new(server.stdout.take().expect("Xvfb's stdout"))
            .read_line(&mut number);
        let number = number.trim().to_owned();
        if read.is_err() || number.is_empty() || !number.bytes().all(|b| b.is_ascii_digit()) {
            let _ = server.kill();
            let _ = server.wait();
            panic!("Xvfb did not start (it said {number:?})");
        }
        (server, number)
    }

    /// The `DISPLAY` its clients use.
    pub fn display(&self) -> &str {
        &self.display
    }

    /// Kills the server at once (SIGKILL), as a crash would, and waits for it to be gone;
    /// then removes the lock file and socket file a crashed server leaves behind, which would
    /// otherwise hand a later server a number whose socket it cannot take.
    pub fn kill(&mut self) {
        let _ = self.server.kill();
        let _ = self.server.wait();
        let number = &self.display[1..];
        let _ = std::fs::remove_file(format!("/tmp/.X{number}-lock"));
        let _ = std::fs::remove_file(format!("/tmp/.X11-unix/X{number}"));
    }
}

impl Drop for XServer {
    /// Stops the server (SIGTERM, so it removes its lock file and socket) and waits for it.
    fn drop(&mut self) {
        if let Ok(None) = self.server.try_wait() {
            #[cfg(target_os = "linux")]
            // SAFETY: kill(2) on our own child's pid, which is not reaped yet.
            unsafe {
                libc::kill(self.server.id() as libc::pid_t, libc::SIGTERM);
            }
            #[cfg(not(target_os = "linux"))]
            let _ = self.server.kill();
            let _ = self.server.wait();
        }
    }
}

/// Runs the shell `script` with a fresh [`XServer`] of one screen (`1280x720x24` and the
/// like) as its `DISPLAY`, one at a time ([`x_server_lock`]), and returns how it exited.
pub fn run_on_x_server(screen: &str, script: &str) -> std::process::ExitStatus {
    let _one_at_a_time = x_server_lock();
    let server = XServer::start(screen);
    Command::new("sh")
        .args(["-c", script])
        .env("DISPLAY", server.display())
        .env_remove("XAUTHORITY")
        .status()
        .expect("sh runs")
}

/// Whether the shell finds `tool` as a command.
fn on_path(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// A copy of the shipped scene folder `scenes/NAME` in a new temporary folder (named with
/// `tag`), for tests that change a scene's files.
pub fn scene_copy(name: &str, tag: &str) -> std::io::Result<TempDir> {
    let dir = TempDir::new(tag)?;
    let src = project_root().join("scenes").join(name);
    for entry in std::fs::read_dir(src)? {
        let entry = entry?;
        std::fs::copy(entry.path(), dir.path().join(entry.file_name()))?;
    }
    Ok(dir)
}

/// A uniquely named temporary folder, removed with everything in it when dropped (tests
/// must not leave files behind or collide with each other). The `tempfile` crate's folder,
/// named after the test that made it, so one left behind by a killed run says whose it is.
#[derive(Debug)]
pub struct TempDir(tempfile::TempDir);

impl TempDir {
    /// Creates a fresh folder `inbetween-TAG-...` under the system's temporary directory.
    pub fn new(tag: &str) -> std::io::Result<Self> {
        tempfile::Builder::new()
            .prefix(&format!("inbetween-{tag}-"))
            .tempdir()
            .map(TempDir)
    }

    /// The folder's path.
    pub fn path(&self) -> &Path {
        self.0.path()
    }
}

/// The five real drawn sequences the in-between quality is measured on (foundation and
/// regression acceptance alike): a folder under the shared data and the glob of its frames.
pub const WALK_SEQUENCES: [(&str, &str); 5] = [
    ("registry/toon/robot", "*walk*"),
    ("registry/toon/zombie", "*walk*"),
    ("registry/toon/female_adventurer", "*walk*"),
    ("registry/toon/male_adventurer", "*walk*"),
    ("public/alien", "*.png"),
];

/// The report `inbetween eval --json` wrote to `path` and its method names in column
/// order: what every eval test reads first.
pub fn eval_report(path: &Path) -> (serde_json::Value, Vec<String>) {
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let methods = report["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap().to_string())
        .collect();
    (report, methods)
}

/// Runs `command` and returns its output, failing the test with the command's standard
/// error when it cannot start or does not succeed: what every command-line test checks first.
pub fn run_ok(command: &mut Command) -> Output {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("cannot start {command:?}: {e}"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Writes the whole of `bytes` to `path` at once, either by a rename over it (from
/// `path` + `.tmp`, what editors and deploy tools do) or in place: the two ways a watched
/// file changes under a running daemon, which the reload tests alternate.
pub fn write_whole(path: &Path, bytes: &[u8], by_rename: bool) {
    if by_rename {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        std::fs::write(&tmp, bytes).unwrap();
        std::fs::rename(&tmp, path).unwrap();
    } else {
        std::fs::write(path, bytes).unwrap();
    }
}

/// CRC-32 (IEEE), the checksum of a PNG chunk: for building PNG files by hand and
/// patching their headers in tests.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

fn png_chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let start = out.len();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    let crc = crc32(&out[start..]);
    out.extend_from_slice(&crc.to_be_bytes());
}

/// A zlib stream holding `raw` in one stored (uncompressed) block.
fn zlib_stored(raw: &[u8]) -> Vec<u8> {
    let mut out = vec![0x78, 0x01, 0x01];
    let len = raw.len() as u16;
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&(!len).to_le_bytes());
    out.extend_from_slice(raw);
    let (mut a, mut b) = (1u32, 0u32);
    for &x in raw {
        a = (a + x as u32) % 65521;
        b = (b + a) % 65521;
    }
    out.extend_from_slice(&((b << 16) | a).to_be_bytes());
    out
}

/// A 2 x 2 palette PNG (every pixel index 0) whose palette chunk holds exactly `palette`,
/// with every checksum right, so only the palette can be wrong: the smallest file that
/// reaches a decoder's palette handling (a ragged palette once panicked inside it).
pub fn palette_png(palette: &[u8]) -> Vec<u8> {
    let mut out = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    png_chunk(&mut out, b"IHDR", &[0, 0, 0, 2, 0, 0, 0, 2, 8, 3, 0, 0, 0]);
    png_chunk(&mut out, b"PLTE", palette);
    png_chunk(&mut out, b"IDAT", &zlib_stored(&[0, 0, 0, 0, 0, 0]));
    png_chunk(&mut out, b"IEND", &[]);
    out
}

/// Makes a named pipe at `path` (Linux), for tests that a FIFO is refused without blocking.
#[cfg(target_os = "linux")]
pub fn make_fifo(path: &Path) {
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).expect("no NUL in path");
    // SAFETY: a valid NUL-terminated path; mkfifo has no other preconditions.
    let made = unsafe { libc::mkfifo(c.as_ptr(), 0o644) };
    assert_eq!(made, 0, "mkfifo {}", path.display());
}

/// Runs the `cases` of a test program without the libtest harness (`harness = false`), one
/// after another on the main thread: for tests that count the whole process's allocations,
/// where the harness's own threads (its "running for over 60 seconds" notice) would be
/// counted too. An argument that is not a flag runs only the cases whose names contain it.
pub fn run_cases(cases: &[(&str, fn())]) {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    for (name, case) in cases {
        if filters.is_empty() || filters.iter().any(|f| name.contains(f.as_str())) {
            println!("test {name} ...");
            case();
            println!("test {name} ... ok");
        }
    }
}
