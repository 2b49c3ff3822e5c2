//! A predefined 2D skeleton aligned to a component's morphological skeleton (paper section
//! 4.1: "the skeleton of a character is specified by moving the bones of that predefined
//! skeleton to align to the bones of the obtained skeletons").
//!
//! In: a mask (one component, or the union of a character's components) and a template
//! (biped, quadruped, stem). Out: a [`FittedSkeleton`] of named joints and bones, written as
//! a TOML snippet a scene file can include and a user can correct by hand.
//!
//! Alignment: the template starts fitted to the mask's bounding box, then a few rounds of
//! iterative closest points move it by a similarity (scale, rotation, translation; Umeyama's
//! closed form) onto the thinned skeleton; finally every joint snaps to its nearest skeleton
//! pixel, and extremity joints (head top, hands, feet, tip) to the nearest skeleton end.

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::thinning::{endpoints, thin};
use crate::scene::SkeletonTemplate;

impl SkeletonTemplate {
    /// Joints as (name, position in the unit box with y down, is an extremity).
    fn joints(self) -> &'static [(&'static str, [f32; 2], bool)] {
        match self {
            SkeletonTemplate::Biped => &[
                ("head", [0.5, 0.08], true),
                ("neck", [0.5, 0.3], false),
                ("pelvis", [0.5, 0.6], false),
                ("left_shoulder", [0.38, 0.34], false),
                ("left_hand", [0.15, 0.6], true),
                ("right_shoulder", [0.62, 0.34], false),
                ("right_hand", [0.85, 0.6], true),
                ("left_knee", [0.4, 0.78], false),
                ("left_foot", [0.38, 0.97], true),
                ("right_knee", [0.6, 0.78], false),
                ("right_foot", [0.62, 0.97], true),
            ],
            SkeletonTemplate::Quadruped => &[
                ("head", [0.05, 0.2], true),
                ("neck", [0.22, 0.35], false),
                ("withers", [0.3, 0.45], false),
                ("croup", [0.75, 0.45], false),
                ("tail", [0.97, 0.3], true),
                ("front_left_foot", [0.28, 0.97], true),
                ("front_right_foot", [0.36, 0.97], true),
                ("hind_left_foot", [0.72, 0.97], true),
                ("hind_right_foot", [0.8, 0.97], true),
            ],
            SkeletonTemplate::Stem => &[
                ("base", [0.5, 1.0], true),
                ("middle", [0.5, 0.5], false),
                ("tip", [0.5, 0.0], true),
            ],
        }
    }

    /// Bones as (name, from joint, to joint), parent joint first.
    fn bones(self) -> &'static [(&'static str, &'static str, &'static str)] {
        match self {
            SkeletonTemplate::Biped => &[
                ("spine", "pelvis", "neck"),
                ("head", "neck", "head"),
                ("left_collar", "neck", "left_shoulder"),
                ("left_arm", "left_shoulder", "left_hand"),
                ("right_collar", "neck", "right_shoulder"),
                ("right_arm", "right_shoulder", "right_hand"),
                ("left_thigh", "pelvis", "left_knee"),
                ("left_shin", "left_knee", "left_foot"),
                ("right_thigh", "pelvis", "right_knee"),
                ("right_shin", "right_knee", "right_foot"),
            ],
            SkeletonTemplate::Quadruped => &[
                ("neck", "withers", "neck"),
                ("head", "neck", "head"),
                ("back", "withers", "croup"),
                ("tail", "croup", "tail"),
                ("front_left_leg", "withers", "front_left_foot"),
                ("front_right_leg", "withers", "front_right_foot"),
                ("hind_left_leg", "croup", "hind_left_foot"),
                ("hind_right_leg", "croup", "hind_right_foot"),
            ],
            SkeletonTemplate::Stem => &[("lower", "base", "middle"), ("upper", "middle", "tip")],
        }
    }
}

/// One joint: a name and a position in picture pixels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    /// Joint name, unique in its skeleton.
    pub name: String,
    /// Position `[x, y]` in picture pixels.
    pub at: [f32; 2],
}

/// One bone between two named joints (`from` is the parent end).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bone {
    /// Bone name.
    pub name: String,
    /// Parent joint.
    pub from: String,
    /// Child joint.
    pub to: String,
}

/// A skeleton fitted to a picture: what the scene file stores and a user corrects.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FittedSkeleton {
    /// The template it came from.
    pub template: SkeletonTemplate,
    /// Joints in template order.
    pub joints: Vec<Joint>,
    /// Bones in template order.
    pub bones: Vec<Bone>,
}

#[derive(Serialize, Deserialize)]
struct SkeletonFile {
    skeleton: FittedSkeleton,
}

impl FittedSkeleton {
    /// The TOML snippet (a `[skeleton]` table with `[[skeleton.joints]]` and
    /// `[[skeleton.bones]]`), with a header comment saying how it was made.
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(&SkeletonFile {
            skeleton: self.clone(),
        })
        .expect("a skeleton always serialises");
        format!(
            "# Skeleton aligned by `inbetween matte` from the {} template to the matte's \
             morphological skeleton.\n# Positions are picture pixels (x right, y down); move \
             any joint that landed wrong.\n{body}",
            self.template.name()
        )
    }

    /// Parses a snippet written by [`FittedSkeleton::to_toml`] (possibly hand-corrected);
    /// checks that every bone names existing joints.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let file: SkeletonFile = toml::from_str(text).map_err(|e| e.to_string())?;
        let s = file.skeleton;
        for b in &s.bones {
            for end in [&b.from, &b.to] {
                if !s.joints.iter().any(|j| &j.name == end) {
                    return Err(format!("bone `{}` names unknown joint `{end}`", b.name));
                }
            }
        }
        Ok(s)
    }

    /// Position of a named joint.
    pub fn joint(&self, name: &str) -> Option<Vec2> {
        self.joints
            .iter()
            .find(|j| j.name == name)
            .map(|j| Vec2::from(j.at))
    }
}

/// An aligned skeleton with how well the matte's shape supports the template.
#[derive(Clone, Debug)]
pub struct Alignment {
    /// The aligned skeleton.
    pub skeleton: FittedSkeleton,
    /// Extremity joints (head top, hands, feet, tip) that found an end of the matte's own
    /// skeleton near them, and how many the template has.
    pub extremities_found: (usize, usize),
    /// Share of the bones' straight segments (sampled each pixel) that lie on the matte.
    pub bones_inside: f32,
}

/// Least share of the bones' length on the matte for [`Alignment::supported`].
const MIN_BONES_INSIDE: f32 = 0.9;

impl Alignment {
    /// Whether the matte has the template's shape as far as these two measures see: every
    /// extremity found a skeleton end of its own (a limb, a head, a tip) and the bones run
    /// over the matte. A filled disc has no limbs: a quadruped placed on it finds ends for
    /// few of its feet. A blob with enough bumps passes (the shipped cat's face as a
    /// quadruped: 6 of 6 ends, 99 % of the bones on it), and a character whose arms hug its
    /// body does not (the toon walk frames as bipeds: 2 or 3 of 5), so this warns rather
    /// than refuses.
    pub fn supported(&self) -> bool {
        self.extremities_found.0 == self.extremities_found.1
            && self.bones_inside >= MIN_BONES_INSIDE
    }

    /// Why [`Alignment::supported`] is false (or a summary when it is true), for the user.
    pub fn describe(&self) -> String {
        format!(
            "{} of {} extremities of the {} template found a skeleton end of the matte, \
             {:.0} % of its bones lie on it",
            self.extremities_found.0,
            self.extremities_found.1,
            self.skeleton.template.name(),
            100.0 * self.bones_inside
        )
    }
}

/// Aligns `template` to the skeleton of `mask` (`w x h`). `None` for an empty mask.
pub fn align(
    template: SkeletonTemplate,
    mask: &[bool],
    w: usize,
    h: usize,
) -> Option<FittedSkeleton> {
    align_checked(template, mask, w, h).map(|a| a.skeleton)
}

/// [`align`] with the measures of how well the matte supports the template.
pub fn align_checked(
    template: SkeletonTemplate,
    mask: &[bool],
    w: usize,
    h: usize,
) -> Option<Alignment> {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let (x, y) = (i % w, i / w);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if x0 == usize::MAX {
        return None;
    }
    let sk = thin(mask, w, h);
    let points: Vec<Vec2> = (0..w * h)
        .filter(|&i| sk[i])
        .map(|i| Vec2::new((i % w) as f32, (i / w) as f32))
        .collect();
    let ends: Vec<Vec2> = endpoints(&sk, w, h)
        .into_iter()
        .map(|(x, y)| Vec2::new(x as f32, y as f32))
        .collect();
    let origin = Vec2::new(x0 as f32, y0 as f32);
    let size = Vec2::new((x1 - x0 + 1) as f32, (y1 - y0 + 1) as f32);
    let mut joints: Vec<Vec2> = template
        .joints()
        .iter()
        .map(|(_, p, _)| origin + Vec2::from(*p) * size)
        .collect();

    for _ in 0..10 {
        let targets: Vec<Vec2> = joints.iter().map(|&j| nearest(&points, j)).collect();
        let (s, rot, t) = similarity(&joints, &targets);
        joints = joints.iter().map(|&j| s * rot.rotate(j) + t).collect();
    }
    let limit = 0.25 * size.max_element();
    let mut taken = vec![false; ends.len()];
    let mut out = Vec::new();
    let mut found = 0;
    for ((name, _, extremity), &j) in template.joints().iter().zip(&joints) {
        let mut at = nearest(&points, j);
        if *extremity {
            let free = ends
                .iter()
                .enumerate()
                .filter(|(k, _)| !taken[*k])
                .min_by(|a, b| a.1.distance_squared(j).total_cmp(&b.1.distance_squared(j)));
            if let Some((k, &e)) = free
                && e.distance(j) <= limit
            {
                taken[k] = true;
                at = e;
                found += 1;
            }
        }
        out.push(Joint {
            name: name.to_string(),
            at: [at.x, at.y],
        });
    }
    let extremities = template.joints().iter().filter(|j| j.2).count();
    let bones_inside = bones_on_mask(template, &out, mask, w, h);
    let skeleton = FittedSkeleton {
        template,
        joints: out,
        bones: template
            .bones()
            .iter()
            .map(|(n, f, t)| Bone {
                name: n.to_string(),
                from: f.to_string(),
                to: t.to_string(),
            })
            .collect(),
    };
    Some(Alignment {
        skeleton,
        extremities_found: (found, extremities),
        bones_inside,
    })
}

/// Share of points sampled a pixel apart along the bones' segments that fall on `mask`.
fn bones_on_mask(
    template: SkeletonTemplate,
    joints: &[Joint],
    mask: &[bool],
    w: usize,
    h: usize,
) -> f32 {
    let at = |name: &str| {
        joints
            .iter()
            .find(|j| j.name == name)
            .map(|j| Vec2::from(j.at))
    };
    let (mut on, mut all) = (0usize, 0usize);
    for (_, from, to) in template.bones() {
        let (Some(a), Some(b)) = (at(from), at(to)) else {
            continue;
        };
        let steps = a.distance(b).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let p = a.lerp(b, k as f32 / steps as f32).round();
            all += 1;
            let (x, y) = (p.x as usize, p.y as usize);
            on += (p.x >= 0.0 && p.y >= 0.0 && x < w && y < h && mask[y * w + x]) as usize;
        }
    }
    if all == 0 {
        0.0
    } else {
        on as f32 / all as f32
    }
}

fn nearest(points: &[Vec2], p: Vec2) -> Vec2 {
    points
        .iter()
        .copied()
        .min_by(|a, b| a.distance_squared(p).total_cmp(&b.distance_squared(p)))
        .unwrap_or(p)
}

/// Least-squares similarity `dst ~ s R src + t` (Umeyama 1991, in 2D).
fn similarity(src: &[Vec2], dst: &[Vec2]) -> (f32, Vec2, Vec2) {
    let n = src.len() as f32;
    let ms = src.iter().sum::<Vec2>() / n;
    let md = dst.iter().sum::<Vec2>() / n;
    let (mut a, mut b, mut var) = (0.0f32, 0.0f32, 0.0f32);
    for (s, d) in src.iter().zip(dst) {
        let (p, q) = (*s - ms, *d - md);
        a += p.dot(q);
        b += p.perp_dot(q);
        var += p.length_squared();
    }
    let norm = (a * a + b * b).sqrt();
    if var <= 0.0 || norm <= 0.0 {
        return (1.0, Vec2::X, md - ms);
    }
    let rot = Vec2::new(a / norm, b / norm);
    let s = norm / var;
    (s, rot, md - s * rot.rotate(ms))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stick figure with a known answer: head disc, body bar, splayed legs and arms.
    fn stick_figure() -> (Vec<bool>, usize, usize) {
        let (w, h) = (60, 100);
        let mut m = vec![false; w * h];
        let mut paint = |x: f32, y: f32, r: f32| {
            for yy in 0..h {
                for xx in 0..w {
                    if (xx as f32 - x).powi(2) + (yy as f32 - y).powi(2) <= r * r {
                        m[yy * w + xx] = true;
                    }
                }
            }
        };
        for t in 0..=40 {
            let t = t as f32 / 40.0;
            paint(30.0, 10.0, 7.0); // head
            paint(30.0, 15.0 + 45.0 * t, 4.0); // body
            paint(30.0 - 18.0 * t, 60.0 + 35.0 * t, 3.0); // left leg
            paint(30.0 + 18.0 * t, 60.0 + 35.0 * t, 3.0); // right leg
            paint(30.0 - 22.0 * t, 28.0 + 22.0 * t, 2.5); // left arm
            paint(30.0 + 22.0 * t, 28.0 + 22.0 * t, 2.5); // right arm
        }
        (m, w, h)
    }

    #[test]
    fn biped_lands_on_a_stick_figure() {
        let (m, w, h) = stick_figure();
        let checked = align_checked(SkeletonTemplate::Biped, &m, w, h).unwrap();
        assert!(checked.supported(), "{}", checked.describe());
        let sk = checked.skeleton;
        let near = |name: &str, x: f32, y: f32, tol: f32| {
            let p = sk.joint(name).unwrap();
            assert!(
                p.distance(Vec2::new(x, y)) <= tol,
                "{name} at {p:?}, want near ({x}, {y})"
            );
        };
        near("left_foot", 12.0, 95.0, 6.0);
        near("right_foot", 48.0, 95.0, 6.0);
        near("left_hand", 8.0, 50.0, 7.0);
        near("right_hand", 52.0, 50.0, 7.0);
        near("pelvis", 30.0, 60.0, 10.0);
        // Round trip through the file format.
        let text = sk.to_toml();
        assert_eq!(FittedSkeleton::from_toml(&text).unwrap(), sk);
    }

    #[test]
    fn a_disc_does_not_support_a_quadruped() {
        // A filled disc: its thinned skeleton is a point or a short stub, no four legs.
        let (w, h) = (80, 80);
        let m: Vec<bool> = (0..w * h)
            .map(|i| ((i % w) as f32 - 40.0).powi(2) + ((i / w) as f32 - 40.0).powi(2) < 900.0)
            .collect();
        let a = align_checked(SkeletonTemplate::Quadruped, &m, w, h).unwrap();
        assert!(!a.supported(), "{}", a.describe());
    }

    #[test]
    fn bad_snippet_names_the_unknown_joint() {
        let text = "[skeleton]\ntemplate = \"stem\"\n[[skeleton.joints]]\nname = \"base\"\nat = [1.0, 2.0]\n[[skeleton.bones]]\nname = \"lower\"\nfrom = \"base\"\nto = \"tip\"\n";
        let e = FittedSkeleton::from_toml(text).unwrap_err();
        assert!(e.contains("tip"), "{e}");
    }
}
