//! Every example command of README.md, of the pages in `docs/` and of every `--help` text
//! runs as documented.
//!
//! The repository's files (everything but `target/` and dot folders) are copied to a
//! temporary folder, once for each of two lanes that run at once (see [`FIRST_LANE`]), with
//! `../shared` beside the copies pointing at the shared test data, and each example runs in
//! its lane's copy, in documented order, through `sh -c`, exactly as written, with the built `inbetween`
//! first on `PATH` and no display (so `play` goes headless, as the README says it does).
//! Page examples (README.md's and docs/'s) are the lines of their unmarked code blocks (a trailing `\` continues a
//! line, `#` starts a comment); `--help` examples are the indented `inbetween ...` lines
//! under an `Examples` heading of any subcommand's help. Each must exit 0, except:
//!
//! - `bench --assert-budget`, which the README documents as exiting 1 when a budget is
//!   missed: 0 or 1, and the code must agree with the report's `budgets met` line.
//! - Commands that play until stopped (`play` and `style play` without `--seconds`,
//!   `--frames` or a `--path` to play through, and `cargo run --release`, which the README
//!   says runs the program): the test sends them SIGTERM after [`PLAY_SECONDS`] and expects
//!   the documented exit code 0 (the README: SIGINT and SIGTERM exit 0). A pipeline's other
//!   commands (`| ffmpeg ...`) then end on their own.
//! - `cargo test` and `cargo bench` lines are the suites this test belongs to (CI runs them);
//!   they are listed as skipped.
//! - `edit` opens a window, which this headless run has not: listed as skipped
//!   (`tests/author_edit_window.rs` runs it under Xvfb, driven by xdotool).
//!
//! `cargo run --release -- ARGS` lines run as `inbetween ARGS` (the README: the same
//! program). Without the shared data (a fresh clone, outside CI) a block's commands are
//! skipped from its first one that reads `../shared/data` on (the rest may use what it
//! writes). README TOML blocks that start with a comment naming a shipped file (`# scenes/show.toml`)
//! must match that file, so the documented sample cannot drift from the one that ships.

use std::collections::HashSet;
use std::fs;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use testkit::{TempDir, shared_data};

/// How long a command that plays until stopped plays before the test sends SIGTERM.
const PLAY_SECONDS: f64 = 4.0;

/// The examples run in this many lanes at once, each in a copy of the repository of its
/// own: most of their time is spent playing in real time, not computing, so two lanes take
/// about half the time of one.
const LANES: usize = 2;

/// The pages whose examples run in the first lane (the README and what follows from its
/// first scene, and the real-time playing: about as long as the rest); every other page's
/// and the `--help` examples run in the second, each page's in order.
const FIRST_LANE: [&str; 5] = [
    "README.md",
    "docs/first-scene.md",
    "docs/playing.md",
    "docs/trajectories.md",
    "docs/warp.md",
];

/// The lane of the example documented at `origin` (`PAGE:LINE` or a help text).
fn lane_of(origin: &str) -> usize {
    let first = FIRST_LANE.iter().any(|page| {
        origin
            .strip_prefix(page)
            .is_some_and(|r| r.starts_with(':'))
    });
    if first { 0 } else { 1 }
}

/// The longest any one example may take before it counts as hung.
const HUNG_SECONDS: f64 = 240.0;

/// One example and where it is documented.
#[derive(Debug, Clone)]
struct Example {
    /// `README.md:LINE` or `inbetween SUB --help`.
    origin: String,
    /// The command as written.
    command: String,
    /// Which code block it is in (README) or which help text: a skip for missing shared data
    /// skips the rest of its block.
    block: usize,
}

/// What the test does with an example.
#[derive(Debug, PartialEq)]
enum Plan {
    /// Runs it to its end.
    Run,
    /// Runs it and sends SIGTERM after [`PLAY_SECONDS`].
    UntilStopped,
    /// Does not run it, for this reason.
    Skip(&'static str),
}

/// `line` without its trailing shell comment (a `#` at the start or after a space, outside
/// quotes).
fn strip_comment(line: &str) -> &str {
    let (mut single, mut double) = (false, false);
    let mut previous = ' ';
    for (i, c) in line.char_indices() {
        match c {
            '\'' if !double => single = !single,
            '"' if !single => double = !double,
            '#' if !single && !double && previous.is_whitespace() => return line[..i].trim_end(),
            _ => {}
        }
        previous = c;
    }
    line.trim_end()
}

/// The documentation whose examples run: README.md, then every page of `docs/` by name.
fn documentation() -> Vec<(String, String)> {
    let mut pages: Vec<PathBuf> = fs::read_dir(repo_root().join("docs"))
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    pages.retain(|p| p.extension().is_some_and(|e| e == "md"));
    pages.sort();
    std::iter::once(repo_root().join("README.md"))
        .chain(pages)
        .map(|path| {
            let name = path
                .strip_prefix(repo_root())
                .unwrap()
                .display()
                .to_string();
            (name, fs::read_to_string(&path).unwrap())
        })
        .collect()
}

/// The commands of the unmarked (shell) code blocks of the page `name` (its `text`),
/// numbering its blocks on from `first_block`.
fn page_examples(name: &str, text: &str, first_block: usize) -> Vec<Example> {
    let mut out = Vec::new();
    let mut fence: Option<bool> = None; // Some(is a shell block) inside a fence
    let mut block = first_block;
    let mut pending: Option<(usize, String)> = None;
    for (i, raw) in text.lines().enumerate() {
        if let Some(info) = raw.trim_start().strip_prefix("```") {
            fence = match fence {
                None => {
                    block += 1;
                    Some(matches!(info.trim(), "" | "sh" | "bash" | "shell"))
                }
                Some(_) => None,
            };
            continue;
        }
        if fence != Some(true) {
            continue;
        }
        let line = strip_comment(raw);
        let (start, mut command) = pending.take().unwrap_or((i + 1, String::new()));
        match line.strip_suffix('\\') {
            Some(head) => {
                command.push_str(head.trim_end());
                command.push(' ');
                pending = Some((start, command));
            }
            None => {
                command.push_str(line.trim());
                let command = command.trim().to_string();
                if !command.is_empty() {
                    out.push(Example {
                        origin: format!("{name}:{start}"),
                        command,
                        block,
                    });
                }
            }
        }
    }
    out
}

/// The `--help` text of `inbetween ARGS`.
fn help(bin: &Path, args: &[&str]) -> String {
    let out = Command::new(bin)
        .args(args)
        .arg("--help")
        .output()
        .expect("inbetween runs");
    assert!(out.status.success(), "inbetween {args:?} --help failed");
    String::from_utf8(out.stdout).unwrap()
}

/// The subcommands a help text lists under `Commands:` (without `help`).
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| l.trim() != "Commands:")
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| *name != "help")
        .map(str::to_string)
        .collect()
}

/// The `inbetween ...` lines under an `Examples` heading of a help text.
fn help_lines(help: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_examples = false;
    for line in help.lines() {
        if line.trim_start().starts_with("Examples") {
            in_examples = true;
            continue;
        }
        match line.strip_prefix("  ") {
            Some(rest) if in_examples && rest.trim_start().starts_with("inbetween ") => {
                out.push(strip_comment(rest.trim()).to_string());
            }
            _ if line.trim().is_empty() => in_examples = false,
            _ if in_examples && !line.starts_with("  ") => in_examples = false,
            _ => {}
        }
    }
    out
}

/// The examples of every subcommand's help, walked from the top-level help.
fn help_examples(bin: &Path, first_block: usize) -> Vec<Example> {
    let mut out = Vec::new();
    let mut queue: Vec<Vec<String>> = vec![Vec::new()];
    let mut block = first_block;
    while let Some(path) = queue.pop() {
        let args: Vec<&str> = path.iter().map(String::as_str).collect();
        let text = help(bin, &args);
        block += 1;
        for command in help_lines(&text) {
            out.push(Example {
                origin: format!("inbetween {} --help", args.join(" ")),
                command,
                block,
            });
        }
        for sub in subcommands(&text) {
            let mut next = path.clone();
            next.push(sub);
            queue.push(next);
        }
    }
    out
}

/// The command to run for an example: `cargo run --release [-- ARGS]` is `inbetween ARGS`.
fn runnable(command: &str) -> String {
    match command.strip_prefix("cargo run --release") {
        Some(rest) => {
            let args = rest.trim_start().strip_prefix("--").unwrap_or(rest);
            format!("inbetween{args}")
        }
        None => command.to_string(),
    }
}

/// What the test does with `command` (already [`runnable`]).
fn plan(command: &str) -> Plan {
    if command.contains("cargo test") || command.contains("cargo bench") {
        return Plan::Skip("the test and bench suites themselves (CI runs them)");
    }
    // The first `inbetween` of the pipeline and the subcommand words after its flags.
    let words: Vec<&str> = command
        .split('|')
        .find(|part| part.split_whitespace().next() == Some("inbetween"))
        .map(|part| part.split_whitespace().skip(1).collect())
        .unwrap_or_default();
    let subcommand: Vec<&str> = words
        .iter()
        .take_while(|w| !w.starts_with('-') && !w.contains('/') && !w.contains('.'))
        .copied()
        .collect();
    let has = |flag: &str| words.contains(&flag);
    if subcommand.first() == Some(&"edit") {
        return Plan::Skip(
            "the editor needs a window; tests/author_edit_window.rs drives it under Xvfb",
        );
    }
    let plays = match subcommand.as_slice() {
        [] => command.trim_start().starts_with("inbetween"),
        ["play", ..] => true,
        ["style", "play", ..] => !has("--path"),
        _ => false,
    };
    if plays && !has("--seconds") && !has("--frames") {
        Plan::UntilStopped
    } else {
        Plan::Run
    }
}

/// Copies the repository (without `target/` and dot folders) into `to`.
fn copy_repository(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap();
    for entry in fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with('.') || (from == repo_root() && name == "target") {
            continue;
        }
        let kind = entry.file_type().unwrap();
        if kind.is_dir() {
            copy_repository(&entry.path(), &to.join(&*name));
        } else if kind.is_file() {
            fs::copy(entry.path(), to.join(&*name)).unwrap();
        }
    }
}

fn repo_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The processes of process group `group` running `exe`.
fn group_members_running(group: i32, exe: &Path) -> Vec<i32> {
    let mut out = Vec::new();
    for entry in fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(stat) = fs::read_to_string(entry.path().join("stat")) else {
            continue;
        };
        // Fields after the `(comm)`: state, ppid, pgrp, ...
        let Some(after) = stat.rsplit_once(')').map(|(_, rest)| rest) else {
            continue;
        };
        let pgrp = after
            .split_whitespace()
            .nth(2)
            .and_then(|f| f.parse::<i32>().ok());
        if pgrp == Some(group) && fs::read_link(entry.path().join("exe")).is_ok_and(|e| e == exe) {
            out.push(pid);
        }
    }
    out
}

/// What one run gave.
struct Outcome {
    code: Option<i32>,
    seconds: f64,
    stdout: String,
    stderr: String,
}

/// Runs `command` by `sh -c` in `dir`, in a process group of its own; `stop_after`: sends
/// SIGTERM to its `exe` processes then. Anything left in the group is killed at the end.
fn run(command: &str, dir: &Path, bin_dir: &Path, exe: &Path, stop_after: Option<f64>) -> Outcome {
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let logs = dir.with_extension("logs");
    fs::create_dir_all(&logs).unwrap();
    let (out_file, err_file) = (logs.join("stdout"), logs.join("stderr"));
    let start = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(command)
        .current_dir(dir)
        .env("PATH", path)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .stdin(Stdio::null())
        .stdout(fs::File::create(&out_file).unwrap())
        .stderr(fs::File::create(&err_file).unwrap())
        .process_group(0)
        .spawn()
        .expect("sh runs");
    let group = child.id() as i32;
    let mut stopped = false;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        let elapsed = start.elapsed().as_secs_f64();
        if let Some(after) = stop_after
            && !stopped
            && elapsed >= after
        {
            for pid in group_members_running(group, exe) {
                // SAFETY: kill has no memory effects; the pid is one of our group's.
                unsafe { libc::kill(pid, libc::SIGTERM) };
            }
            stopped = true;
        }
        if elapsed > HUNG_SECONDS {
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    // SAFETY: as above, for the whole group (ESRCH when it is gone is fine).
    unsafe { libc::kill(-group, libc::SIGKILL) };
    let _ = child.wait();
    Outcome {
        code: status.and_then(|s| s.code()),
        seconds: start.elapsed().as_secs_f64(),
        stdout: fs::read_to_string(&out_file).unwrap_or_default(),
        stderr: fs::read_to_string(&err_file).unwrap_or_default(),
    }
}

/// Whether a run of `command` exited as documented; `Err` says how it did not.
fn judge(command: &str, outcome: &Outcome) -> Result<(), String> {
    let Some(code) = outcome.code else {
        return Err(format!(
            "no exit code: hung past {HUNG_SECONDS} s or killed by a signal"
        ));
    };
    if command.contains("--assert-budget") {
        let met = outcome
            .stdout
            .lines()
            .find(|l| l.starts_with("budgets met"))
            .map(|l| l.trim_end().ends_with("true"));
        return match (met, code) {
            (Some(true), 0) | (Some(false), 1) => Ok(()),
            _ => Err(format!(
                "exit {code} with `budgets met` {met:?}: the README says 1 exactly when missed"
            )),
        };
    }
    if code == 0 {
        Ok(())
    } else {
        Err(format!("exit {code}"))
    }
}

/// Holds an exclusive lock on a file in the temporary folder for as long as it lives: the
/// examples use fixed ports (`--metrics 127.0.0.1:9090`), so two runs of this test on one
/// machine (several worktrees) take turns.
struct MachineLock {
    _file: fs::File,
}

impl MachineLock {
    fn take() -> MachineLock {
        let file =
            fs::File::create(std::env::temp_dir().join("inbetween-readme-examples.lock")).unwrap();
        // SAFETY: flock on a file descriptor we own.
        let rc = unsafe { libc::flock(std::os::fd::AsRawFd::as_raw_fd(&file), libc::LOCK_EX) };
        assert_eq!(rc, 0, "flock");
        MachineLock { _file: file }
    }
}

#[test]
fn every_readme_and_help_example_runs_as_documented() {
    let _lock = MachineLock::take();
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_inbetween"))
        .canonicalize()
        .unwrap();
    let bin_dir = bin.parent().unwrap().to_path_buf();
    let mut examples = Vec::new();
    for (name, text) in documentation() {
        let first_block = examples.last().map_or(0, |e: &Example| e.block);
        examples.extend(page_examples(&name, &text, first_block));
    }
    let readme_blocks = examples.last().map_or(0, |e| e.block);
    examples.extend(help_examples(&bin, readme_blocks));
    assert!(
        examples.len() > 40,
        "found only {} examples: is the README parsed?",
        examples.len()
    );

    let root = TempDir::new("readme-examples").unwrap();
    let repos: Vec<PathBuf> = (0..LANES)
        .map(|lane| root.path().join(format!("repo-{lane}")))
        .collect();
    for repo in &repos {
        copy_repository(repo_root(), repo);
    }
    let shared = shared_data();
    if let Some(data) = &shared {
        let target = data.parent().unwrap().canonicalize().unwrap();
        std::os::unix::fs::symlink(target, root.path().join("shared")).unwrap();
    }

    // Which examples run, and how, in the order they are documented.
    let mut seen = HashSet::new();
    let mut skipped_blocks = HashSet::new();
    let mut lanes: Vec<Vec<(&Example, String, Option<f64>)>> = vec![Vec::new(); LANES];
    for example in &examples {
        let command = runnable(&example.command);
        if !seen.insert(command.clone()) {
            println!("{:<28} same as above: {command}", example.origin);
            continue;
        }
        let mut plan = plan(&command);
        if shared.is_none()
            && (command.contains("../shared/data") || skipped_blocks.contains(&example.block))
        {
            skipped_blocks.insert(example.block);
            plan = Plan::Skip("needs ../shared/data (absent here)");
        }
        let stop_after = match plan {
            Plan::Skip(why) => {
                println!("{:<28} SKIPPED ({why}): {command}", example.origin);
                continue;
            }
            Plan::UntilStopped => Some(PLAY_SECONDS),
            Plan::Run => None,
        };
        lanes[lane_of(&example.origin)].push((example, command, stop_after));
    }

    let total = Instant::now();
    let ran: usize = lanes.iter().map(Vec::len).sum();
    let failures: Vec<String> = std::thread::scope(|scope| {
        let workers: Vec<_> = lanes
            .iter()
            .zip(&repos)
            .map(|(lane, repo)| {
                let (bin_dir, bin) = (&bin_dir, &bin);
                scope.spawn(move || {
                    let mut failures = Vec::new();
                    for (example, command, stop_after) in lane {
                        let outcome = run(command, repo, bin_dir, bin, *stop_after);
                        let verdict = judge(command, &outcome);
                        println!(
                            "{:<28} {:>6.1} s  exit {:<4} {}{command}",
                            example.origin,
                            outcome.seconds,
                            outcome.code.map_or("-".into(), |c| c.to_string()),
                            if stop_after.is_some() {
                                format!("(SIGTERM after {PLAY_SECONDS} s) ")
                            } else {
                                String::new()
                            }
                        );
                        if let Err(why) = verdict {
                            let tail: Vec<&str> = outcome.stderr.lines().rev().take(12).collect();
                            let tail: Vec<&str> = tail.into_iter().rev().collect();
                            failures.push(format!(
                                "{} `{command}`: {why}\n    {}",
                                example.origin,
                                tail.join("\n    ")
                            ));
                        }
                    }
                    failures
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    println!(
        "{ran} examples run in {:.0} s",
        total.elapsed().as_secs_f64()
    );
    assert!(
        failures.is_empty(),
        "{} example(s) failed as documented:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The README's TOML blocks that name a shipped file in their first line match that file
/// (from its first line that is neither blank nor a comment).
#[test]
fn readme_samples_are_the_shipped_files() {
    let pages = documentation();
    let mut blocks = Vec::new();
    let mut current: Option<Vec<&str>> = None;
    for line in pages.iter().flat_map(|(_, text)| text.lines()) {
        match (&mut current, line.trim_start().strip_prefix("```")) {
            (None, Some("toml")) => current = Some(Vec::new()),
            (Some(_), Some(_)) => blocks.push(current.take().unwrap()),
            (Some(lines), None) => lines.push(line),
            _ => {}
        }
    }
    let mut matched = 0;
    for block in blocks {
        let Some(name) = block.first().and_then(|l| l.strip_prefix("# ")) else {
            continue;
        };
        let file = repo_root().join(name.trim());
        if !file.is_file() {
            continue;
        }
        let text = fs::read_to_string(&file).unwrap();
        let body: Vec<&str> = text
            .lines()
            .skip_while(|l| l.trim().is_empty() || l.starts_with('#'))
            .collect();
        assert_eq!(
            block[1..].join("\n"),
            body.join("\n"),
            "README's copy of {name} differs from the file"
        );
        matched += 1;
    }
    // scenes/show.toml and scenes/garden/retarget-sample.toml.
    assert!(
        matched >= 2,
        "the README shows the shipped samples ({matched})"
    );
}

#[test]
fn commands_are_read_as_a_shell_reads_them() {
    assert_eq!(
        strip_comment("inbetween eval dir --glob '*walk*' --json r.json   # scores"),
        "inbetween eval dir --glob '*walk*' --json r.json"
    );
    assert_eq!(strip_comment("sed -i 's/a#b/c/' f"), "sed -i 's/a#b/c/' f");
    let text = "```\na \\\n    b # c\nd\n```\n```toml\nx = 1\n```\n";
    let found = page_examples("docs/x.md", text, 3);
    let commands: Vec<&str> = found.iter().map(|e| e.command.as_str()).collect();
    assert_eq!(commands, ["a b", "d"]);
    assert_eq!(found[0].origin, "docs/x.md:2");
    assert_eq!(
        found[0].block, 4,
        "blocks are numbered on from the page before"
    );
    assert_eq!(lane_of("README.md:20"), 0);
    assert_eq!(lane_of("docs/playing.md:4"), 0);
    assert_eq!(lane_of("docs/style.md:44"), 1);
    assert_eq!(lane_of("inbetween fit --help"), 1);
    assert_eq!(runnable("cargo run --release"), "inbetween");
    assert_eq!(
        runnable("cargo run --release -- check x"),
        "inbetween check x"
    );
    assert_eq!(plan("inbetween play"), Plan::UntilStopped);
    assert_eq!(plan("inbetween play s.toml --seconds 3"), Plan::Run);
    assert_eq!(
        plan("inbetween play s.toml --sink y4m:- | ffmpeg -i - out.mp4"),
        Plan::UntilStopped
    );
    assert_eq!(plan("inbetween style play m.json"), Plan::UntilStopped);
    assert_eq!(plan("inbetween style play m.json --path c.csv"), Plan::Run);
    assert_eq!(plan("inbetween render a.png b.png"), Plan::Run);
    assert!(matches!(plan("cargo test --release"), Plan::Skip(_)));
}
