//! The frames of one drawn sequence, read from a folder and placed on one canvas.

use std::path::Path;

use crate::error::InputError;
use crate::raster::{Pixmap, load_picture};

/// Frames sorted by file name, all on one canvas (bottom centres aligned).
#[derive(Clone, Debug)]
pub struct Sequence {
    /// (file name, frame) in name order.
    pub frames: Vec<(String, Pixmap)>,
}

/// Reads the files of `dir` whose names match `pattern` (`*` any run, `?` one character),
/// sorted by name, and places them on the smallest canvas holding all of them, each with
/// its bottom centre at the canvas's bottom centre.
pub fn load_sequence(dir: &Path, pattern: &str) -> Result<Sequence, InputError> {
    let entries = std::fs::read_dir(dir).map_err(|e| {
        let what = if e.kind() == std::io::ErrorKind::NotFound {
            "folder not found".to_string()
        } else {
            format!("cannot list folder: {e}")
        };
        InputError::file(dir, what)
    })?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| glob_match(pattern, n))
        .collect();
    names.sort();
    if names.len() < 3 {
        return Err(InputError::file(
            dir,
            format!(
                "{} file(s) match `{pattern}`; a sequence needs at least 3 frames",
                names.len()
            ),
        ));
    }
    let pictures = names
        .iter()
        .map(|n| load_picture(&dir.join(n)))
        .collect::<Result<Vec<_>, _>>()?;
    let w = pictures.iter().map(Pixmap::width).max().unwrap_or(0);
    let h = pictures.iter().map(Pixmap::height).max().unwrap_or(0);
    let frames = names
        .into_iter()
        .zip(pictures)
        .map(|(n, p)| {
            let placed = place_bottom_centre(&p, w, h);
            (n, placed)
        })
        .collect();
    Ok(Sequence { frames })
}

/// Copies `p` onto a transparent `w` x `h` canvas with bottom centres aligned.
fn place_bottom_centre(p: &Pixmap, w: u32, h: u32) -> Pixmap {
    if (p.width(), p.height()) == (w, h) {
        return p.clone();
    }
    let mut out = Pixmap::new(w, h);
    let ox = ((w - p.width()) / 2) as usize;
    let oy = (h - p.height()) as usize;
    let row = p.width() as usize * 4;
    for y in 0..p.height() as usize {
        let dst = ((oy + y) * w as usize + ox) * 4;
        out.data_mut()[dst..dst + row].copy_from_slice(&p.data()[y * row..(y + 1) * row]);
    }
    out
}

/// Whether `name` matches the shell-style `pattern` (`*` and `?`; everything else literal).
pub fn glob_match(pattern: &str, name: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let n: Vec<char> = name.chars().collect();
    // Greedy matching with backtracking to the last star: linear for typical patterns.
    let (mut pi, mut ni) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while ni < n.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == n[ni]) {
            pi += 1;
            ni += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some((pi, ni));
            pi += 1;
        } else if let Some((sp, sn)) = star {
            pi = sp + 1;
            ni = sn + 1;
            star = Some((sp, sn + 1));
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globs() {
        assert!(glob_match("*.png", "a.png"));
        assert!(glob_match("*walk*", "robot_walk3.png"));
        assert!(!glob_match("*walk*", "robot_idle.png"));
        assert!(glob_match("p?_walk*.png", "p1_walk01.png"));
        assert!(!glob_match("*.png", "a.png.txt"));
        assert!(glob_match("*", ""));
        assert!(glob_match("a*b*c", "aXbYbZc"));
    }

    #[test]
    fn bottom_centre_placement() {
        let p = Pixmap::from_straight(2, 1, vec![255; 8]).unwrap();
        let out = place_bottom_centre(&p, 4, 3);
        assert_eq!(out.alpha(1, 2), 255);
        assert_eq!(out.alpha(2, 2), 255);
        assert_eq!(out.alpha(0, 2), 0);
        assert_eq!(out.alpha(1, 1), 0);
    }
}
