//! Shows: a playlist of contents with durations and transitions (cut or cross-fade) that
//! loops. A [`Show`] is itself a [`Content`], so the runtime plays and hot-reloads it like
//! a scene. The show file:
//!
//! ```toml
//! loop = true                 # default: true; false holds the last frame
//! [[show]]
//! file = "intro.toml"         # relative to the show file's folder
//! seconds = 10
//! transition = "crossfade"    # into the next entry: "cut" (default) or "crossfade"
//! transition_seconds = 1.0
//! [[show]]
//! file = "garden.toml"
//! seconds = 30
//! ```
//!
//! Reloading a show re-prepares only the entries whose files changed ([`ShowLoader`] keeps
//! the prepared contents of unchanged files), so editing durations is cheap.

use std::collections::HashMap;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::InputError;
use crate::raster::Pixmap;

use crate::runtime::content::{Content, Loader, View, utf8};
use crate::runtime::playback::blend_into;

/// How one entry hands over to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transition {
    /// Switch at the boundary.
    Cut,
    /// Dissolve into the next entry over its last `frames` frames.
    CrossFade {
        /// Length of the dissolve.
        frames: u64,
    },
}

/// One entry of a show.
pub struct ShowEntry<C> {
    /// What plays.
    pub content: Arc<C>,
    /// For how long, in frames.
    pub frames: u64,
    /// How it ends.
    pub transition: Transition,
}

/// A playlist of contents; frame `n` of the show shows frame `n` of the entry due then.
pub struct Show<C> {
    entries: Vec<ShowEntry<C>>,
    looped: bool,
    total: u64,
}

/// The show's playback state: one state per entry and a scratch frame for dissolves.
pub struct ShowState<S> {
    states: Vec<S>,
    scratch: Pixmap,
}

impl<C: Content> Show<C> {
    /// A show of `entries` (at least one, each at least one frame long, all together fewer
    /// than 2^64 frames).
    pub fn new(entries: Vec<ShowEntry<C>>, looped: bool) -> Option<Self> {
        if entries.is_empty() || entries.iter().any(|e| e.frames == 0) {
            return None;
        }
        let total = entries
            .iter()
            .try_fold(0u64, |sum, e| sum.checked_add(e.frames))?;
        Some(Show {
            entries,
            looped,
            total,
        })
    }

    /// Frames in one pass through the show.
    pub fn total_frames(&self) -> u64 {
        self.total
    }

    /// The entry showing at show frame `n`, the frame within it, and the dissolve weight of
    /// the next entry (0 outside a cross-fade).
    pub fn locate(&self, n: u64) -> (usize, Option<(usize, u32)>) {
        let m = if self.looped {
            n % self.total
        } else {
            n.min(self.total - 1)
        };
        let mut start = 0;
        for (i, e) in self.entries.iter().enumerate() {
            let end = start + e.frames;
            if m < end {
                let next = if i + 1 < self.entries.len() {
                    Some(i + 1)
                } else if self.looped {
                    Some(0)
                } else {
                    None
                };
                let fade = match (e.transition, next) {
                    (Transition::CrossFade { frames }, Some(j))
                        if frames > 0 && m + frames >= end =>
                    {
                        let into = m + frames - end;
                        Some((j, ((into + 1) * 256 / (frames + 1)) as u32))
                    }
                    _ => None,
                };
                return (i, fade);
            }
            start = end;
        }
        (self.entries.len() - 1, None)
    }
}

impl<C: Content> Content for Show<C> {
    type State = ShowState<C::State>;

    fn canvas_size(&self) -> (u32, u32) {
        self.entries[0].content.canvas_size()
    }

    fn new_state(&self, seed: Option<u64>, out_size: (u32, u32), fps: u32) -> Self::State {
        ShowState {
            states: self
                .entries
                .iter()
                .map(|e| e.content.new_state(seed, out_size, fps))
                .collect(),
            scratch: Pixmap::new(out_size.0, out_size.1),
        }
    }

    fn render(&self, state: &mut Self::State, n: u64, view: &View, out: &mut Pixmap) {
        let entry_view = |c: &C| {
            View::fit(c.canvas_size(), view.out_size(), view.rotation())
                .with_backdrop(view.backdrop())
        };
        let (i, fade) = self.locate(n);
        let current = &self.entries[i].content;
        match fade {
            None => current.render(&mut state.states[i], n, &entry_view(current), out),
            Some((j, t)) => {
                current.render(
                    &mut state.states[i],
                    n,
                    &entry_view(current),
                    &mut state.scratch,
                );
                let next = &self.entries[j].content;
                next.render(&mut state.states[j], n, &entry_view(next), out);
                blend_into(out, &state.scratch, t);
            }
        }
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ShowFile {
    #[serde(rename = "loop", default = "yes")]
    looped: bool,
    show: Vec<EntrySpec>,
}

/// The longest show entry: a year. Longer is a typo (and `1e300` seconds would overflow
/// the frame count).
const MAX_ENTRY_SECONDS: f64 = 366.0 * 86_400.0;

fn yes() -> bool {
    true
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct EntrySpec {
    file: PathBuf,
    seconds: f64,
    #[serde(default)]
    transition: Option<String>,
    #[serde(default)]
    transition_seconds: Option<f64>,
}

/// Whether `path` is a show file (a TOML file with a top-level `show` list).
pub fn is_show_file(path: &Path) -> bool {
    crate::input_file::read_text(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.get("show").is_some_and(|v| v.is_array()))
}

struct Cached<C> {
    print: u64,
    deps: Vec<PathBuf>,
    content: Arc<C>,
}

/// Loads show files, loading each entry with the inner loader and reusing the prepared
/// contents of entries whose files did not change.
pub struct ShowLoader<L: Loader> {
    inner: L,
    fps: u32,
    cache: HashMap<PathBuf, Cached<L::Content>>,
    deps: Vec<PathBuf>,
}

fn print_of(files: &[&Path]) -> u64 {
    let mut h = DefaultHasher::new();
    for f in files {
        let meta = std::fs::metadata(f).ok();
        meta.as_ref().map(|m| m.len()).hash(&mut h);
        meta.and_then(|m| m.modified().ok()).hash(&mut h);
    }
    h.finish()
}

impl<L: Loader> ShowLoader<L> {
    /// A show loader over `inner` for a clock at `fps`.
    pub fn new(inner: L, fps: u32) -> Self {
        ShowLoader {
            inner,
            fps: fps.max(1),
            cache: HashMap::new(),
            deps: Vec::new(),
        }
    }

    fn entry(&mut self, path: &Path) -> Result<Arc<L::Content>, InputError> {
        if let Some(c) = self.cache.get(path) {
            let mut files: Vec<&Path> = vec![path];
            files.extend(c.deps.iter().map(PathBuf::as_path));
            if print_of(&files) == c.print {
                return Ok(c.content.clone());
            }
        }
        let content = self.inner.load(path)?;
        let deps = self.inner.dependencies();
        let mut files: Vec<&Path> = vec![path];
        files.extend(deps.iter().map(PathBuf::as_path));
        let print = print_of(&files);
        self.cache.insert(
            path.to_path_buf(),
            Cached {
                print,
                deps,
                content: content.clone(),
            },
        );
        Ok(content)
    }
}

impl<L: Loader> Loader for ShowLoader<L> {
    type Content = Show<L::Content>;

    fn parse(&mut self, path: &Path, bytes: &[u8]) -> Result<Arc<Self::Content>, InputError> {
        let text = utf8(path, bytes)?;
        let spec: ShowFile = toml::from_str(text)
            .map_err(|e| crate::toml_error::input_error(path, text, &e, "show TOML"))?;
        if spec.show.is_empty() {
            return Err(InputError::key(path, "show", "lists no entries"));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut entries = Vec::with_capacity(spec.show.len());
        let mut used = Vec::new();
        for (i, e) in spec.show.iter().enumerate() {
            let key = |k: &str| format!("show[{i}].{k}");
            if !(e.seconds.is_finite() && e.seconds > 0.0 && e.seconds <= MAX_ENTRY_SECONDS) {
                return Err(InputError::key(
                    path,
                    key("seconds"),
                    format!(
                        "must be a positive number of seconds, at most {MAX_ENTRY_SECONDS} \
                         (a year)"
                    ),
                ));
            }
            let frames = (e.seconds * self.fps as f64).round().max(1.0) as u64;
            let transition = match (
                e.transition.as_deref().unwrap_or("cut"),
                e.transition_seconds,
            ) {
                ("cut", None) => Transition::Cut,
                ("cut", Some(_)) => {
                    return Err(InputError::key(
                        path,
                        key("transition_seconds"),
                        "a cut has no duration",
                    ));
                }
                ("crossfade", secs) => {
                    let secs = secs.unwrap_or(1.0);
                    let fade = (secs * self.fps as f64).round() as u64;
                    if !(secs.is_finite() && secs > 0.0) || fade >= frames {
                        return Err(InputError::key(
                            path,
                            key("transition_seconds"),
                            "must be positive and shorter than the entry",
                        ));
                    }
                    Transition::CrossFade { frames: fade }
                }
                (other, _) => {
                    return Err(InputError::key(
                        path,
                        key("transition"),
                        format!("`{other}` is not a transition; use \"cut\" or \"crossfade\""),
                    ));
                }
            };
            let file = dir.join(&e.file);
            let content = self.entry(&file)?;
            used.push(file);
            entries.push(ShowEntry {
                content,
                frames,
                transition,
            });
        }
        self.cache.retain(|p, _| used.contains(p));
        self.deps = self
            .cache
            .iter()
            .flat_map(|(p, c)| std::iter::once(p.clone()).chain(c.deps.iter().cloned()))
            .collect();
        Show::new(entries, spec.looped)
            .map(Arc::new)
            .ok_or_else(|| InputError::key(path, "show", "the entries are too long together"))
    }

    fn dependencies(&self) -> Vec<PathBuf> {
        self.deps.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::content::test_pattern::TestPattern;
    use crate::content::test_pattern::TestPatternLoader;
    use crate::runtime::content::Rotation;

    fn pattern(bg: [u8; 3]) -> Arc<TestPattern> {
        Arc::new(TestPattern {
            background: bg,
            ..TestPattern::default()
        })
    }

    #[test]
    fn show_cuts_fades_and_loops_at_the_right_frames() {
        let show = Show::new(
            vec![
                ShowEntry {
                    content: pattern([200, 0, 0]),
                    frames: 10,
                    transition: Transition::CrossFade { frames: 3 },
                },
                ShowEntry {
                    content: pattern([0, 0, 200]),
                    frames: 5,
                    transition: Transition::Cut,
                },
            ],
            true,
        )
        .unwrap();
        assert_eq!(show.locate(0), (0, None));
        assert_eq!(show.locate(6), (0, None));
        assert_eq!(show.locate(7), (0, Some((1, 64))));
        assert_eq!(show.locate(9), (0, Some((1, 192))));
        assert_eq!(show.locate(10), (1, None));
        assert_eq!(show.locate(15), (0, None), "loops");
        let view = View::fit(show.canvas_size(), (64, 36), Rotation::None);
        let mut st = show.new_state(None, (64, 36), 30);
        let mut out = Pixmap::new(64, 36);
        show.render(&mut st, 8, &view, &mut out);
        // Half-way through the dissolve: old red 200 * 128/256, new blue 200 * 128/256.
        assert_eq!(out.pixel(63, 0), [100, 0, 100, 255]);
        show.render(&mut st, 12, &view, &mut out);
        assert_eq!(out.pixel(63, 0), [0, 0, 200, 255]);
    }

    #[test]
    fn entry_lengths_that_overflow_the_frame_count_are_refused() {
        let long = |frames| ShowEntry {
            content: pattern([0, 0, 0]),
            frames,
            transition: Transition::Cut,
        };
        assert!(Show::new(vec![long(u64::MAX), long(1)], true).is_none());
        assert!(Show::new(vec![long(u64::MAX - 1), long(1)], true).is_some());
        let dir = testkit::TempDir::new("show-overflow").unwrap();
        std::fs::write(dir.path().join("a.toml"), "[test_pattern]\n").unwrap();
        let show = dir.path().join("show.toml");
        let text = "[[show]]\nfile = \"a.toml\"\nseconds = 1e300\n\
                    [[show]]\nfile = \"a.toml\"\nseconds = 0.0333\n";
        let err = ShowLoader::new(TestPatternLoader, 30)
            .parse(&show, text.as_bytes())
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("show[0].seconds") && err.contains("a year"),
            "{err}"
        );
    }

    #[test]
    fn loader_reads_entries_relative_to_the_show_and_names_bad_keys() {
        let dir = std::env::temp_dir().join(format!("inbetween-show-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("a.toml"),
            "[test_pattern]\nbackground = [1, 2, 3]\n",
        )
        .unwrap();
        let show_file = dir.join("show.toml");
        std::fs::write(
            &show_file,
            "[[show]]\nfile = \"a.toml\"\nseconds = 2\ntransition = \"crossfade\"\n\
             [[show]]\nfile = \"a.toml\"\nseconds = 1\n",
        )
        .unwrap();
        assert!(is_show_file(&show_file));
        assert!(!is_show_file(&dir.join("a.toml")));
        let mut loader = ShowLoader::new(TestPatternLoader, 30);
        let show = loader.load(&show_file).unwrap();
        assert_eq!(show.total_frames(), 90);
        assert_eq!(loader.dependencies(), vec![dir.join("a.toml")]);
        std::fs::write(
            &show_file,
            "[[show]]\nfile = \"a.toml\"\nseconds = 2\ntransition = \"wipe\"\n",
        )
        .unwrap();
        let err = loader.load(&show_file).err().unwrap().to_string();
        assert!(
            err.contains("show[0].transition") && err.contains("wipe"),
            "{err}"
        );
        std::fs::write(
            &show_file,
            "[[show]]\nfile = \"missing.toml\"\nseconds = 2\n",
        )
        .unwrap();
        let err = loader.load(&show_file).err().unwrap().to_string();
        assert!(err.contains("missing.toml"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
