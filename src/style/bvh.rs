//! BVH motion-capture files: HIERARCHY (a joint tree with offsets and channels) and MOTION
//! (one line of channel values per frame). Text in, a [`Skeleton`] and a [`Motion`] out;
//! every malformed input is an [`InputError`] naming the file and the line.

use std::path::Path;

use nalgebra::Vector3;

use crate::error::InputError;

/// A coordinate axis named by a BVH channel (`Xrotation`, `Yposition`, ...).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Axis {
    /// The x axis.
    X,
    /// The y axis (up in both shared files).
    Y,
    /// The z axis.
    Z,
}

impl Axis {
    /// The unit vector along this axis.
    pub fn unit(self) -> Vector3<f64> {
        match self {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
            Axis::Z => Vector3::z(),
        }
    }
}

/// One animated degree of freedom of a joint, in the order the file lists them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// A translation along an axis, in file units, added to the joint's offset.
    Position(Axis),
    /// A rotation about an axis, in degrees.
    Rotation(Axis),
}

/// One joint of the hierarchy. Joints are stored in file order, so a parent always comes
/// before its children and forward kinematics is one pass.
#[derive(Clone, Debug)]
pub struct Joint {
    /// The joint's name as written after `ROOT` or `JOINT`.
    pub name: String,
    /// Index of the parent joint; `None` for the root.
    pub parent: Option<usize>,
    /// Rest translation from the parent, in file units.
    pub offset: Vector3<f64>,
    /// The joint's channels in file order (3 or 6).
    pub channels: Vec<Channel>,
    /// Index of this joint's first value within a frame's channel values.
    pub first_value: usize,
    /// Offsets of `End Site` blocks directly under this joint (drawn as bone tips).
    pub end_sites: Vec<Vector3<f64>>,
}

/// The joint tree of a BVH file.
#[derive(Clone, Debug)]
pub struct Skeleton {
    /// All joints, parents before children; joint 0 is the root.
    pub joints: Vec<Joint>,
    /// Number of channel values in one frame.
    pub values_per_frame: usize,
}

impl Skeleton {
    /// The index of the joint called `name` (ASCII case-insensitive), if there is one.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints
            .iter()
            .position(|j| j.name.eq_ignore_ascii_case(name))
    }
}

/// A parsed BVH file: the skeleton and its frames.
#[derive(Clone, Debug)]
pub struct Motion {
    /// The joint tree.
    pub skeleton: Skeleton,
    /// Seconds per frame (`Frame Time:`).
    pub frame_time: f64,
    /// All frames' channel values, frame-major (`frames * skeleton.values_per_frame`).
    pub values: Vec<f64>,
}

impl Motion {
    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.values.len() / self.skeleton.values_per_frame.max(1)
    }

    /// The channel values of frame `n`.
    pub fn frame(&self, n: usize) -> &[f64] {
        let k = self.skeleton.values_per_frame;
        &self.values[n * k..(n + 1) * k]
    }

    /// Frames per second, rounded to the nearest integer (at least 1).
    pub fn fps(&self) -> usize {
        ((1.0 / self.frame_time).round() as usize).max(1)
    }
}

/// Reads and parses a BVH file.
pub fn load(path: &Path) -> Result<Motion, InputError> {
    let text = crate::input_file::read_text(path)?;
    parse(&text).map_err(|e| InputError::file(path, e.to_string()))
}

/// Why a BVH text could not be parsed, with the 1-based line where it was noticed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {what}")]
pub struct ParseError {
    /// 1-based line number (the last line when the file ends too early).
    pub line: usize,
    /// What is wrong.
    pub what: String,
}

/// Largest frame count accepted, so a corrupt header cannot ask for a huge allocation.
const MAX_FRAMES: usize = 10_000_000;

/// Most joints accepted. Motion-capture skeletons have 20 to 100 (fingers included); the
/// style fit's PCA works on a square matrix of 3 values per joint, so 10,000 joints would
/// need gigabytes before any error could be given.
pub const MAX_JOINTS: usize = 256;

/// Largest magnitude of an offset or channel value (file units or degrees): ten kilometres
/// in centimetres. Larger values are corruption, and squared in the features they would
/// overflow to infinity and stall the fit.
pub const MAX_VALUE: f64 = 1e6;

/// Shortest and longest frame time accepted (10 kHz to one frame per 10 s): speeds are
/// distances divided by it.
const FRAME_TIME_RANGE: std::ops::RangeInclusive<f64> = 1e-4..=10.0;

/// Whitespace-separated words with their line numbers, read on demand.
struct Words<'a> {
    lines: std::iter::Peekable<std::iter::Enumerate<std::str::Lines<'a>>>,
    current: std::str::SplitWhitespace<'a>,
    line: usize,
}

impl<'a> Words<'a> {
    fn new(text: &'a str) -> Self {
        Words {
            lines: text.lines().enumerate().peekable(),
            current: "".split_whitespace(),
            line: 0,
        }
    }

    fn next(&mut self) -> Option<(usize, &'a str)> {
        loop {
            if let Some(w) = self.current.next() {
                return Some((self.line, w));
            }
            let (i, l) = self.lines.next()?;
            self.line = i + 1;
            self.current = l.split_whitespace();
        }
    }

    fn expect(&mut self, what: &str) -> Result<(usize, &'a str), ParseError> {
        self.next().ok_or_else(|| ParseError {
            line: self.line,
            what: format!("file ends early: expected {what}"),
        })
    }

    fn expect_word(&mut self, word: &str) -> Result<usize, ParseError> {
        let (line, w) = self.expect(&format!("`{word}`"))?;
        if w == word {
            Ok(line)
        } else {
            Err(ParseError {
                line,
                what: format!("expected `{word}`, found `{w}`"),
            })
        }
    }

    fn number(&mut self, what: &str) -> Result<f64, ParseError> {
        let (line, w) = self.expect(what)?;
        parse_number(w).ok_or_else(|| ParseError {
            line,
            what: format!(
                "expected a number of magnitude at most {MAX_VALUE} for {what}, found `{w}`"
            ),
        })
    }

    /// The rest of the current line as one string (for joint names with spaces).
    fn rest_of_line(&mut self) -> String {
        let rest: Vec<&str> = self.current.by_ref().collect();
        rest.join(" ")
    }
}

fn parse_number(w: &str) -> Option<f64> {
    w.parse::<f64>().ok().filter(|v| v.abs() <= MAX_VALUE)
}

fn channel(line: usize, w: &str) -> Result<Channel, ParseError> {
    let axis = match w.as_bytes().first().map(u8::to_ascii_uppercase) {
        Some(b'X') => Axis::X,
        Some(b'Y') => Axis::Y,
        Some(b'Z') => Axis::Z,
        _ => {
            return Err(ParseError {
                line,
                what: format!("unknown channel `{w}`"),
            });
        }
    };
    match w.get(1..).map(str::to_ascii_lowercase).as_deref() {
        Some("rotation") => Ok(Channel::Rotation(axis)),
        Some("position") => Ok(Channel::Position(axis)),
        _ => Err(ParseError {
            line,
            what: format!("unknown channel `{w}`"),
        }),
    }
}

fn offset(words: &mut Words) -> Result<Vector3<f64>, ParseError> {
    words.expect_word("OFFSET")?;
    Ok(Vector3::new(
        words.number("OFFSET x")?,
        words.number("OFFSET y")?,
        words.number("OFFSET z")?,
    ))
}

fn channels(words: &mut Words, joint: &str) -> Result<Vec<Channel>, ParseError> {
    let line = words.expect_word("CHANNELS")?;
    let (_, w) = words.expect("a channel count")?;
    let count: usize = match w.parse() {
        Ok(n @ (3 | 6)) => n,
        _ => {
            return Err(ParseError {
                line,
                what: format!("joint `{joint}`: channel count must be 3 or 6, found `{w}`"),
            });
        }
    };
    let mut list = Vec::with_capacity(count);
    for _ in 0..count {
        let (l, w) = words.expect("a channel name")?;
        if l != line {
            return Err(ParseError {
                line,
                what: format!(
                    "joint `{joint}`: CHANNELS says {count} but lists {} on its line",
                    list.len()
                ),
            });
        }
        let c = channel(l, w)?;
        if list.contains(&c) {
            return Err(ParseError {
                line,
                what: format!("joint `{joint}`: channel `{w}` listed twice"),
            });
        }
        list.push(c);
    }
    let rotations = list
        .iter()
        .filter(|c| matches!(c, Channel::Rotation(_)))
        .count();
    if rotations != 3 {
        return Err(ParseError {
            line,
            what: format!("joint `{joint}`: needs exactly 3 rotation channels, found {rotations}"),
        });
    }
    Ok(list)
}

/// Parses BVH text (use [`load`] for files: it adds the file name to errors).
pub fn parse(text: &str) -> Result<Motion, ParseError> {
    let mut words = Words::new(text);
    words.expect_word("HIERARCHY")?;
    let skeleton = hierarchy(&mut words)?;
    motion(&mut words, skeleton)
}

fn hierarchy(words: &mut Words) -> Result<Skeleton, ParseError> {
    words.expect_word("ROOT")?;
    let mut joints: Vec<Joint> = Vec::new();
    let mut values = 0usize;
    // Open blocks: `Some(joint index)` for a joint, `None` for an End Site.
    let mut open: Vec<Option<usize>> = Vec::new();
    let mut start_joint = |words: &mut Words,
                           joints: &mut Vec<Joint>,
                           open: &mut Vec<Option<usize>>,
                           parent: Option<usize>|
     -> Result<(), ParseError> {
        let name = words.rest_of_line();
        let line = words.line;
        if name.is_empty() {
            return Err(ParseError {
                line,
                what: "a joint needs a name".into(),
            });
        }
        if joints.len() == MAX_JOINTS {
            return Err(ParseError {
                line,
                what: format!("more than {MAX_JOINTS} joints; a skeleton has at most that many"),
            });
        }
        words.expect_word("{")?;
        let offset = offset(words)?;
        let channels = channels(words, &name)?;
        joints.push(Joint {
            name,
            parent,
            offset,
            first_value: values,
            end_sites: Vec::new(),
            channels,
        });
        values += joints.last().map_or(0, |j| j.channels.len());
        open.push(Some(joints.len() - 1));
        Ok(())
    };
    start_joint(words, &mut joints, &mut open, None)?;
    while let Some(&top) = open.last() {
        let (line, w) = words.expect("`JOINT`, `End Site` or `}`")?;
        match (w, top) {
            ("}", _) => {
                open.pop();
            }
            ("JOINT", Some(parent)) => start_joint(words, &mut joints, &mut open, Some(parent))?,
            ("End", Some(parent)) => {
                words.expect_word("Site")?;
                words.expect_word("{")?;
                let o = offset(words)?;
                joints[parent].end_sites.push(o);
                open.push(None);
            }
            _ => {
                return Err(ParseError {
                    line,
                    what: format!("expected `JOINT`, `End Site` or `}}`, found `{w}`"),
                });
            }
        }
    }
    Ok(Skeleton {
        joints,
        values_per_frame: values,
    })
}

fn motion(words: &mut Words, skeleton: Skeleton) -> Result<Motion, ParseError> {
    words.expect_word("MOTION")?;
    let line = words.expect_word("Frames:")?;
    let (_, w) = words.expect("the frame count")?;
    let frames: usize = w.parse().map_err(|_| ParseError {
        line,
        what: format!("expected a whole number of frames, found `{w}`"),
    })?;
    if frames == 0 {
        return Err(ParseError {
            line,
            what: "the file has zero frames".into(),
        });
    }
    if frames > MAX_FRAMES {
        return Err(ParseError {
            line,
            what: format!("{frames} frames is more than the {MAX_FRAMES} accepted"),
        });
    }
    let line = words.expect_word("Frame")?;
    words.expect_word("Time:")?;
    let frame_time = words.number("the frame time")?;
    if !FRAME_TIME_RANGE.contains(&frame_time) {
        return Err(ParseError {
            line,
            what: format!(
                "frame time must be {} to {} seconds, found {frame_time}",
                FRAME_TIME_RANGE.start(),
                FRAME_TIME_RANGE.end()
            ),
        });
    }
    let trailing = words.rest_of_line();
    if !trailing.is_empty() {
        return Err(ParseError {
            line: words.line,
            what: format!("unexpected `{trailing}` after the frame time"),
        });
    }
    let k = skeleton.values_per_frame;
    let mut values = Vec::with_capacity(frames.min(1 << 16) * k);
    let mut frame_line = words.line + 1;
    for n in 0..frames {
        let Some((line, text)) = next_nonblank_line(words) else {
            return Err(ParseError {
                line: frame_line.saturating_sub(1).max(1),
                what: format!("file ends after {n} of {frames} frames (truncated?)"),
            });
        };
        frame_line = line + 1;
        let before = values.len();
        for w in text.split_whitespace() {
            let v = parse_number(w).ok_or_else(|| ParseError {
                line,
                what: format!(
                    "frame {}: `{w}` is not a number of magnitude at most {MAX_VALUE}",
                    n + 1
                ),
            })?;
            values.push(v);
        }
        let got = values.len() - before;
        if got != k {
            return Err(ParseError {
                line,
                what: format!("frame {} has {got} values, the hierarchy needs {k}", n + 1),
            });
        }
    }
    let extra = std::iter::from_fn(|| next_nonblank_line(words)).count();
    if extra > 0 {
        // Exporters sometimes write a frame more than they declare; the header wins.
        tracing::warn!("BVH: ignoring {extra} frame line(s) after the {frames} declared");
    }
    Ok(Motion {
        skeleton,
        frame_time,
        values,
    })
}

/// The next line holding any non-blank text, with its 1-based number.
fn next_nonblank_line<'a>(words: &mut Words<'a>) -> Option<(usize, &'a str)> {
    loop {
        let (i, l) = words.lines.next()?;
        words.line = i + 1;
        if !l.trim().is_empty() {
            return Some((i + 1, l));
        }
    }
}
