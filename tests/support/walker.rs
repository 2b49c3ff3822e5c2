//! A walking figure drawn with known joints, for the tests of the rig J shows in the editor
//! (in process and in a window): two legs one colour, the near limbs drawn over the far
//! ones, each limb's outline in ink (included by those tests:
//! `#[path = "support/walker.rs"] mod walker;`).

use glam::Vec2;
use inbetween::raster::Pixmap;
use inbetween::rig::trace::segment_distance;

pub const INK: [u8; 4] = [20, 20, 30, 255];
pub const SKIN: [u8; 4] = [230, 190, 150, 255];
pub const SHIRT: [u8; 4] = [200, 40, 40, 255];
pub const LEG: [u8; 4] = [40, 60, 190, 255];
/// Radii of the trunk and the head, a leg and an arm.
pub const TRUNK: f32 = 8.0;
pub const HEAD: f32 = 10.0;
pub const LEG_R: f32 = 5.5;
pub const ARM_R: f32 = 4.0;

pub fn v(x: f32, y: f32) -> Vec2 {
    Vec2::new(x, y)
}

/// Paints a capsule (segment `a`-`b`, radius `r`) in `rgba` with a two-pixel ink outline,
/// over what is there.
pub fn outlined(p: &mut Pixmap, a: Vec2, b: Vec2, r: f32, rgba: [u8; 4]) {
    for y in 0..p.height() {
        for x in 0..p.width() {
            let d = segment_distance(v(x as f32, y as f32), a, b);
            if d <= r {
                let c = if d <= r - 2.0 { rgba } else { INK };
                p.fill_rect([x, y, x + 1, y + 1], c);
            }
        }
    }
}

/// A walking figure's joints: the near leg forward (or back), the far leg the other way.
pub struct Figure {
    pub pelvis: Vec2,
    /// The top of the trunk (the shoulders).
    pub shoulders: Vec2,
    pub head: Vec2,
    /// Knee and foot, near leg first.
    pub legs: [[Vec2; 2]; 2],
    /// Elbow and hand, near arm first.
    pub arms: [[Vec2; 2]; 2],
}

pub fn walker(near_forward: bool) -> Figure {
    let forward = [v(80.0, 120.0), v(84.0, 155.0)];
    let back = [v(52.0, 120.0), v(26.0, 142.0)];
    let arm_forward = [v(86.0, 62.0), v(92.0, 86.0)];
    let arm_back = [v(42.0, 62.0), v(38.0, 86.0)];
    let (legs, arms) = if near_forward {
        ([forward, back], [arm_back, arm_forward])
    } else {
        ([back, forward], [arm_forward, arm_back])
    };
    Figure {
        pelvis: v(64.0, 92.0),
        shoulders: v(64.0, 48.0),
        head: v(64.0, 36.0),
        legs,
        arms,
    }
}

/// Where the head's circle meets the trunk's top cap: the narrowest place between them,
/// the joint the head turns about.
pub fn neck(f: &Figure) -> Vec2 {
    let (h, t) = (f.head.y, f.shoulders.y);
    let y = (HEAD * HEAD - TRUNK * TRUNK - h * h + t * t) / (2.0 * (t - h));
    v(f.head.x, y)
}

/// Draws `f` back to front: far arm, far leg, trunk, head, near leg, near arm; both legs
/// one colour, the arms the shirt's.
pub fn draw(f: &Figure) -> Pixmap {
    let mut p = Pixmap::new(128, 170);
    let limb = |p: &mut Pixmap, root: Vec2, [m, e]: [Vec2; 2], r: f32, c: [u8; 4]| {
        outlined(p, root, m, r, c);
        outlined(p, m, e, r, c);
    };
    limb(&mut p, f.shoulders, f.arms[1], ARM_R, SHIRT);
    limb(&mut p, f.pelvis, f.legs[1], LEG_R, LEG);
    outlined(&mut p, f.pelvis, f.shoulders, TRUNK, SHIRT);
    outlined(&mut p, f.head, f.head, HEAD, SKIN);
    limb(&mut p, f.pelvis, f.legs[0], LEG_R, LEG);
    limb(&mut p, f.shoulders, f.arms[0], ARM_R, SHIRT);
    p
}

/// The figure's true joints by the rig's names (arms apart: which is near is only
/// known where an outline shows it).
pub fn truth(f: &Figure) -> Vec<(&'static str, Vec2)> {
    vec![
        ("pelvis", f.pelvis),
        ("neck", neck(f)),
        ("head", f.head),
        ("near_knee", f.legs[0][0]),
        ("near_foot", f.legs[0][1]),
        ("far_knee", f.legs[1][0]),
        ("far_foot", f.legs[1][1]),
    ]
}
