//! `inbetween new`: a scene folder from pictures alone.
//!
//! The character stands in the middle of the canvas and the props beside it (the first on
//! its left, the second on its right, and so on outwards), everyone's drawn pixels resting
//! on one ground line. The canvas is 16:9 and tall enough for the tallest picture with room
//! above it (at least 480 x 270), or the background picture's shape, grown to hold the row.
//! Each prop sways about the bottom centre of what it draws. The scene file explains each
//! key in a comment, so arranging it further (`inbetween edit`, or a text editor) starts
//! from a file that already plays.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::InputError;
use crate::raster::{Pixmap, load_picture};
use crate::rig::scene_text::skeleton_comment;
use crate::scene::Cycle;

use super::staged_folder::StagedFolder;
use crate::atomic_file::write_new;

/// The scene file `new` writes in the folder.
pub const SCENE_FILE: &str = "scene.toml";

/// What goes into a new scene: a character's key poses, props, an optional background.
#[derive(Clone, Debug)]
pub struct NewScene {
    /// The character's key poses in order, two or more (pictures with alpha).
    pub poses: Vec<PathBuf>,
    /// How the poses follow each other (written to the scene when there are more than two
    /// poses or it is a loop).
    pub cycle: Cycle,
    /// Props, each one picture that sways.
    pub props: Vec<PathBuf>,
    /// A picture scaled to fill the canvas behind everything.
    pub background: Option<PathBuf>,
    /// How pose and prop pictures without alpha (JPEG photos, opaque PNGs) are cut out.
    pub matte: CutOut,
}

/// What `new` does with a pose or prop picture that has no transparent pixel, which would
/// otherwise be drawn as one opaque block.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CutOut {
    /// Refuse it, saying how to cut it out (`--matte`).
    #[default]
    Refuse,
    /// Give its actor an automatic matte: `matte = {}` (the whole picture), or, for the
    /// character's poses, `matte = { rect = [x, y, w, h] }` when a rectangle is given.
    Matte(Option<[u32; 4]>),
}

/// The smallest canvas a new scene gets.
const MIN_CANVAS: (u32, u32) = (480, 270);
/// Canvas pixels between two actors' drawn pixels in the row.
const GAP: u32 = 24;
/// Canvas pixels between the row and the canvas's left and right edges.
const MARGIN: u32 = 32;
/// The sky colour under a scene without a background picture.
const SKY: &str = "#9fd3f0";

/// A new prop's sway: a small plant's (the demo bush's values).
const SWAY_AMPLITUDE_DEG: f64 = 5.0;
const SWAY_LENGTH_M: f64 = 1.5;
const SWAY_DAMPING: f64 = 0.05;
/// Seconds for the character's A -> B -> A cycle: a relaxed walking step.
const PERIOD_S: f64 = 0.9;

/// Seconds per step of a longer key-pose sequence: a walk of eight drawings round is a
/// one-second cycle (a drawing every three frames at 24 fps, an animator's "on threes").
const SEQUENCE_STEP_S: f64 = 0.125;

/// The bounding box of a picture's drawn pixels (alpha >= 128), exclusive ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Drawn {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// One past the right column.
    pub x1: u32,
    /// One past the bottom row.
    pub y1: u32,
}

impl Drawn {
    /// The drawn box of `picture`, or `None` when it draws nothing.
    pub fn of(picture: &Pixmap) -> Option<Drawn> {
        let (w, h) = (picture.width(), picture.height());
        let mut b: Option<Drawn> = None;
        for y in 0..h {
            for x in 0..w {
                if picture.alpha(x, y) >= 128 {
                    let d = b.get_or_insert(Drawn {
                        x0: x,
                        y0: y,
                        x1: x + 1,
                        y1: y + 1,
                    });
                    d.x0 = d.x0.min(x);
                    d.x1 = d.x1.max(x + 1);
                    d.y1 = y + 1;
                }
            }
        }
        b
    }

    fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    fn height(&self) -> u32 {
        self.y1 - self.y0
    }
}

/// Where a new scene puts everything.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Canvas width and height.
    pub canvas: (u32, u32),
    /// The character's `at` (pose A's top-left corner).
    pub character: [i64; 2],
    /// Each prop's `at`, in the order given.
    pub props: Vec<[i64; 2]>,
}

/// Lays out a character (pose A's drawn box, and the wider of the two poses' drawn widths)
/// and props (their drawn boxes) on one ground line, on a canvas of the background's
/// shape when there is one (its size in pixels).
pub fn layout(
    character: Drawn,
    character_width: u32,
    props: &[Drawn],
    background: Option<(u32, u32)>,
) -> Layout {
    let tallest = props
        .iter()
        .map(Drawn::height)
        .chain([character.height()])
        .max()
        .unwrap_or(1);
    // Left to right: the even-numbered props outwards from the character, the character,
    // the odd-numbered props outwards. The character stands at the canvas's centre, so the
    // canvas is wide enough for the wider side twice.
    let left: Vec<usize> = (0..props.len()).step_by(2).collect();
    let right: Vec<usize> = (1..props.len()).step_by(2).collect();
    let side = |ids: &[usize]| ids.iter().map(|&i| props[i].width() + GAP).sum::<u32>();
    let half = side(&left).max(side(&right));
    let need_w = character_width + 2 * half + 2 * MARGIN;
    let need_h = (tallest * 8).div_ceil(5).max(MIN_CANVAS.1);
    let canvas = match background {
        Some((bw, bh)) => {
            let k = (need_w as f64 / bw as f64).max(need_h as f64 / bh as f64);
            if k <= 1.0 {
                (bw, bh)
            } else {
                let even = |v: f64| ((v / 2.0).ceil() * 2.0) as u32;
                (even(bw as f64 * k), even(bh as f64 * k))
            }
        }
        None => {
            let h = need_h.next_multiple_of(2);
            let w = (h * 16).div_ceil(9).max(need_w).max(MIN_CANVAS.0);
            (w.next_multiple_of(2), h)
        }
    };
    let ground = canvas.1 as i64 - (canvas.1 as i64 / 10).max(16);
    let stand = |d: Drawn, left_edge: i64| [left_edge - d.x0 as i64, ground - d.y1 as i64];
    let centre_x = (canvas.0 as i64 - character_width as i64) / 2;
    let character_at = stand(character, centre_x);
    let mut prop_at = vec![[0, 0]; props.len()];
    let mut x = centre_x;
    for &i in &left {
        x -= (props[i].width() + GAP) as i64;
        prop_at[i] = stand(props[i], x);
    }
    let mut x = centre_x + (character_width + GAP) as i64;
    for &i in &right {
        prop_at[i] = stand(props[i], x);
        x += (props[i].width() + GAP) as i64;
    }
    Layout {
        canvas,
        character: character_at,
        props: prop_at,
    }
}

/// A picture read for the new scene.
struct Picture {
    source: PathBuf,
    /// Its file name in the scene folder.
    name: String,
    size: (u32, u32),
    drawn: Drawn,
    /// No pixel is transparent: the actor needs a matte.
    opaque: bool,
}

impl Picture {
    /// Reads and decodes `source` (refusing what `check` would refuse), naming its copy
    /// so it clashes with none of `taken`.
    fn read(source: &Path, taken: &mut Vec<String>) -> Result<Picture, InputError> {
        let pixels = load_picture(source)?;
        let opaque = pixels.data().chunks_exact(4).all(|px| px[3] == 255);
        let drawn = Drawn::of(&pixels).ok_or_else(|| {
            InputError::file(
                source,
                "draws nothing (every pixel is transparent): nothing would be seen",
            )
        })?;
        let file = source
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| !n.is_empty())
            .ok_or_else(|| InputError::file(source, "is not a file name"))?;
        let (stem, ext) = match file.rsplit_once('.') {
            Some((s, e)) if !s.is_empty() => (s.to_string(), format!(".{e}")),
            _ => (file.clone(), String::new()),
        };
        let mut name = file;
        let mut k = 2;
        while taken.contains(&name) || name == SCENE_FILE {
            name = format!("{stem}_{k}{ext}");
            k += 1;
        }
        taken.push(name.clone());
        Ok(Picture {
            source: source.to_path_buf(),
            name,
            size: (pixels.width(), pixels.height()),
            drawn,
            opaque,
        })
    }

    /// Reads a pose or prop picture: one without alpha is refused unless `cut_out` mattes it.
    fn read_cut_out(
        source: &Path,
        taken: &mut Vec<String>,
        cut_out: CutOut,
    ) -> Result<Picture, InputError> {
        let picture = Picture::read(source, taken)?;
        if picture.opaque && cut_out == CutOut::Refuse {
            return Err(InputError::file(
                source,
                "has no transparent pixel, so the whole picture would be drawn as one block; \
                 add --matte to cut its subject out automatically (--rect x,y,w,h around the \
                 character helps), or give a picture with alpha",
            ));
        }
        Ok(picture)
    }

    /// An actor name from the file name: letters, digits, `_` and `-`, unique among `taken`.
    fn actor_name(&self, taken: &mut Vec<String>) -> String {
        let stem = self.name.rsplit_once('.').map_or(&*self.name, |(s, _)| s);
        let clean: String = stem
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let base = if clean.trim_matches('_').is_empty() {
            "actor".to_string()
        } else {
            clean
        };
        let mut name = base.clone();
        let mut k = 2;
        while taken.contains(&name) {
            name = format!("{base}_{k}");
            k += 1;
        }
        taken.push(name.clone());
        name
    }
}

/// A TOML string literal.
fn quoted(text: &str) -> String {
    toml_edit::Value::from(text).to_string()
}

/// Makes the scene folder `dir` (refused when it exists, unless `force`): reads and checks
/// every picture, then builds the whole folder in a hidden sibling ([`StagedFolder`]): the
/// pictures copied in, a commented `scene.toml`, and with `force` the folder's other files.
/// `validate` checks the staged scene file; only when it passes does the folder move into
/// place (with `force`, replacing the old one in one step). A refused picture, a scene
/// that does not validate or an I/O error midway leave `dir` exactly as it was. Returns
/// the scene file's path and what `validate` returned.
pub fn create<T, E: From<InputError>>(
    dir: &Path,
    request: &NewScene,
    force: bool,
    validate: impl FnOnce(&Path) -> Result<T, E>,
) -> Result<(PathBuf, T), E> {
    if let Ok(meta) = std::fs::symlink_metadata(dir) {
        if meta.file_type().is_symlink() {
            return Err(InputError::file(
                dir,
                "is a symlink; refusing to replace what it points to: name the folder itself",
            )
            .into());
        }
        if !meta.is_dir() {
            return Err(InputError::file(dir, "exists and is not a folder").into());
        }
        if !force {
            return Err(InputError::file(
                dir,
                "already exists; name a new folder, or pass --force to replace the scene in \
                 this one (files of the same names are replaced, the others kept)",
            )
            .into());
        }
    }
    if !(2..=crate::scene::MAX_POSES).contains(&request.poses.len()) {
        return Err(InputError::value(
            "--poses",
            format!(
                "give two to {} pictures (the key poses in order), not {}",
                crate::scene::MAX_POSES,
                request.poses.len()
            ),
        )
        .into());
    }
    let mut files = Vec::new();
    let poses = request
        .poses
        .iter()
        .map(|p| Picture::read_cut_out(p, &mut files, request.matte))
        .collect::<Result<Vec<_>, _>>()?;
    let props = request
        .props
        .iter()
        .map(|p| Picture::read_cut_out(p, &mut files, request.matte))
        .collect::<Result<Vec<_>, _>>()?;
    let background = request
        .background
        .as_deref()
        .map(|p| Picture::read(p, &mut files))
        .transpose()?;
    let text = scene_text(
        (&poses, request.cycle),
        &props,
        background.as_ref(),
        request.matte,
    );
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| InputError::file(parent, format!("cannot make the folder: {e}")))?;
    }
    let staged = StagedFolder::create(dir).map_err(|e| {
        InputError::file(
            dir,
            format!("cannot make a folder beside it to build in: {e}"),
        )
    })?;
    for picture in poses.iter().chain(&props).chain(&background) {
        let to = staged.path().join(&picture.name);
        copy_new(&picture.source, &to).map_err(|e| {
            InputError::file(
                &picture.source,
                format!("cannot copy it into the new scene: {e}"),
            )
        })?;
    }
    let staged_scene = staged.path().join(SCENE_FILE);
    write_new(&staged_scene, text.as_bytes())
        .map_err(|e| InputError::file(dir.join(SCENE_FILE), format!("cannot write: {e}")))?;
    staged
        .carry_over_the_rest()
        .map_err(|e| InputError::file(dir, format!("cannot carry its other files over: {e}")))?;
    let checked = validate(&staged_scene)?;
    staged
        .commit()
        .map_err(|e| InputError::file(dir, format!("cannot move the new scene into place: {e}")))?;
    Ok((dir.join(SCENE_FILE), checked))
}

/// Copies `from` into the new file `to` (create-new: never over anything), flushed.
fn copy_new(from: &Path, to: &Path) -> std::io::Result<()> {
    let mut source = crate::input_file::open_regular(from).map_err(std::io::Error::other)?;
    let mut dest = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(to)?;
    std::io::copy(&mut source, &mut dest)?;
    dest.sync_all()
}

/// The commented scene file for the pictures (the character's poses and their cycle).
fn scene_text(
    (poses, cycle): (&[Picture], Cycle),
    props: &[Picture],
    background: Option<&Picture>,
    cut_out: CutOut,
) -> String {
    let character_width = poses.iter().map(|p| p.drawn.width()).max().unwrap_or(1);
    let drawn: Vec<Drawn> = props.iter().map(|p| p.drawn).collect();
    let plan = layout(
        poses[0].drawn,
        character_width,
        &drawn,
        background.map(|b| b.size),
    );
    let mut names = Vec::new();
    let character = poses[0].actor_name(&mut names);
    let prop_names: Vec<String> = props.iter().map(|p| p.actor_name(&mut names)).collect();
    let mut t = String::new();
    let (w, h) = plan.canvas;
    // Writing to a String cannot fail.
    let _ = writeln!(
        t,
        "# Made by `inbetween new`. Play it with `inbetween play {SCENE_FILE}` and arrange it with\n\
         # `inbetween edit {SCENE_FILE}`; a running player reloads this file whenever it changes.\n\
         # Positions are canvas pixels from the top-left corner, y pointing down.\n\
         \n\
         [scene]\n\
         size = [{w}, {h}]               # canvas width and height in pixels\n\
         fps = 30                        # frames per second of playback\n\
         seed = 1                        # the wind's and the variation's randomness: frame n is reproducible"
    );
    match background {
        Some(b) => {
            let _ = writeln!(
                t,
                "background = {}   # scaled to fill the canvas",
                quoted(&b.name)
            );
        }
        None => {
            let _ = writeln!(
                t,
                "background_color = \"{SKY}\"    # under everything (#rrggbb or #rrggbbaa)"
            );
        }
    }
    let _ = writeln!(
        t,
        "\n# Actors are drawn in file order: the first is furthest back."
    );
    for ((p, name), at) in props.iter().zip(&prop_names).zip(&plan.props) {
        let pivot = [(p.drawn.x0 + p.drawn.x1) / 2, p.drawn.y1];
        let _ = writeln!(
            t,
            "\n[[actor]]\n\
             name = {}   # unique: messages and retarget files refer to it\n\
             picture = {}   # a prop: one picture\n\
             at = [{}, {}]   # canvas position of the picture's top-left corner\n\
             # The prop sways like a damped pendulum in the wind, turning about `pivot` (picture\n\
             # pixels: here the bottom centre of what it draws) by up to `amplitude_deg` degrees;\n\
             # a longer pendulum (`length_m`, metres) swings slower, `damping` is per second.\n\
             sway = {{ pivot = [{}, {}], amplitude_deg = {SWAY_AMPLITUDE_DEG}, length_m = {SWAY_LENGTH_M}, damping = {SWAY_DAMPING} }}",
            quoted(name),
            quoted(&p.name),
            at[0],
            at[1],
            pivot[0],
            pivot[1],
        );
        if p.opaque {
            t.push_str(&matte_line(None));
        }
    }
    let [cx, cy] = plan.character;
    let names: Vec<String> = poses.iter().map(|p| quoted(&p.name)).collect();
    if poses.len() == 2 && cycle == Cycle::PingPong {
        let _ = writeln!(
            t,
            "\n[[actor]]\n\
             name = {}\n\
             # A character: pose A and pose B (alpha is the matte); playback in-betweens them.\n\
             poses = [{}, {}]\n\
             at = [{cx}, {cy}]   # canvas position of pose A's top-left corner (pose B stands on the same spot)\n\
             scale = 1           # canvas pixels per picture pixel\n\
             period = {PERIOD_S}        # seconds for one A -> B -> A cycle",
            quoted(&character),
            names[0],
            names[1],
        );
    } else {
        let steps = match cycle {
            Cycle::PingPong => 2 * (poses.len() - 1),
            Cycle::Loop => poses.len(),
        };
        let period = SEQUENCE_STEP_S * steps as f64;
        let how = match cycle {
            Cycle::PingPong => "to the last and back",
            Cycle::Loop => "round and on to the first again",
        };
        let _ = writeln!(
            t,
            "\n[[actor]]\n\
             name = {}\n\
             # A character: its key poses in order (alpha is the matte); playback in-betweens\n\
             # each pose and the next, {how}.\n\
             poses = [{}]\n\
             cycle = \"{}\"     # \"loop\" (round) or \"pingpong\" (there and back)\n\
             at = [{cx}, {cy}]   # canvas position of the first pose's top-left corner (the others stand on the same spot)\n\
             scale = 1           # canvas pixels per picture pixel\n\
             period = {period}        # seconds for one cycle through the poses",
            quoted(&character),
            names.join(", "),
            cycle.name(),
        );
    }
    if poses.iter().any(|p| p.opaque) {
        let rect = match cut_out {
            CutOut::Matte(rect) => rect,
            CutOut::Refuse => None,
        };
        t.push_str(&matte_line(rect));
    } else if let Some(rig) = found_rig(poses) {
        t.push_str(&rig);
    }
    t
}

/// The rig found in the two poses, as commented scene lines ([`skeleton_comment`]); for a
/// sequence of more poses, a comment saying why none is written (a scene's skeleton gives
/// its joints in two poses).
fn found_rig(poses: &[Picture]) -> Option<String> {
    let [a, b] = poses else {
        return Some(SEQUENCE_RIG.to_string());
    };
    let (a, b) = (load_picture(&a.source).ok()?, load_picture(&b.source).ok()?);
    skeleton_comment([&a, &b])
}

/// What a key-pose sequence's scene says in place of a found rig.
const SEQUENCE_RIG: &str = "# No rig is written for a key-pose sequence: an `[actor.skeleton]` gives its joints in two\n\
     # poses only. `render --parts rig` finds each step's rig from its own two poses, and J in\n\
     # `inbetween edit` shows the rig of the first two.\n";

/// The `matte` line of an actor whose pictures have no alpha.
fn matte_line(rect: Option<[u32; 4]>) -> String {
    let comment = "# the picture has no alpha: its subject is cut out automatically";
    match rect {
        Some([x, y, w, h]) => {
            format!(
                "matte = {{ rect = [{x}, {y}, {w}, {h}] }}   {comment} from this x, y, w, h rectangle\n"
            )
        }
        None => format!(
            "matte = {{}}   {comment}, learning the background from the picture's edges\n\
             # (a rectangle around the subject helps: matte = {{ rect = [x, y, w, h] }}, or M in `inbetween edit`)\n"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxed(x0: u32, y0: u32, x1: u32, y1: u32) -> Drawn {
        Drawn { x0, y0, x1, y1 }
    }

    #[test]
    fn drawn_box_follows_alpha() {
        let mut p = Pixmap::new(10, 8);
        p.fill_rect([2, 3, 6, 5], [255, 255, 255, 255]);
        assert_eq!(Drawn::of(&p), Some(boxed(2, 3, 6, 5)));
        assert_eq!(Drawn::of(&Pixmap::new(4, 4)), None);
    }

    #[test]
    fn everyone_stands_on_one_ground_line_inside_the_canvas() {
        // A 96 x 128 character drawn over (10..86, 4..128) and two 128 x 128 tiles drawing
        // their lower halves.
        let character = boxed(10, 4, 86, 128);
        let tile = boxed(0, 64, 128, 128);
        let plan = layout(character, 76, &[tile, tile], None);
        assert_eq!(plan.canvas, (480, 270));
        let ground = 270 - 27;
        assert_eq!(plan.character[1] + 128, ground);
        for at in &plan.props {
            assert_eq!(at[1] + 128, ground);
        }
        // Left prop, character, right prop, with the gaps between their drawn pixels.
        assert_eq!(plan.props[0][0] + 128 + GAP as i64, plan.character[0] + 10);
        assert_eq!(plan.character[0] + 86 + GAP as i64, plan.props[1][0]);
        // The row is centred.
        let (left, right) = (plan.props[0][0], 480 - (plan.props[1][0] + 128));
        assert!((left - right).abs() <= 1, "{left} {right}");
    }

    #[test]
    fn the_character_stands_in_the_middle_with_one_prop_beside_it() {
        // The README's first scene (docs/first-scene.md): a 96 x 128 robot drawn over (10..86, 4..128) and the
        // bush tile drawing its lower half.
        let character = boxed(10, 4, 86, 128);
        let tile = boxed(0, 64, 128, 128);
        let plan = layout(character, 76, &[tile], None);
        let drawn_centre = plan.character[0] + 10 + 38;
        assert!(
            (drawn_centre - plan.canvas.0 as i64 / 2).abs() <= 1,
            "the character's drawn pixels are centred: {drawn_centre} of {}",
            plan.canvas.0
        );
        assert_eq!(plan.props[0][0] + 128 + GAP as i64, plan.character[0] + 10);
        assert!(plan.props[0][0] >= MARGIN as i64);
    }

    #[test]
    fn a_long_row_widens_the_canvas_and_a_background_keeps_its_shape() {
        let tile = boxed(0, 0, 128, 128);
        let plan = layout(tile, 128, &[tile; 5], None);
        // Three props on the left, two on the right: the canvas holds the left side twice.
        assert_eq!(plan.canvas.0, 128 + 2 * 3 * (128 + GAP) + 2 * MARGIN);
        assert!(plan.props.iter().all(|p| p[0] >= MARGIN as i64));
        let plan = layout(tile, 128, &[], Some((64, 64)));
        assert_eq!(plan.canvas, (270, 270), "a square background stays square");
        let plan = layout(tile, 128, &[], Some((1920, 1080)));
        assert_eq!(
            plan.canvas,
            (1920, 1080),
            "a big background is kept as it is"
        );
    }
}
