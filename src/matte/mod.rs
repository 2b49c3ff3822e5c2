//! Mattes for pictures without alpha (paper section 4.1): stage "matte", before `shape`.
//!
//! In: an opaque picture and a rectangle around the subject (or the whole picture). Out: an
//! alpha [`Matte`] with a soft edge of a pixel, plus the level-set [`Partition`] whose
//! regions become moving components. Later stages take the matte as the picture's alpha.
//!
//! The stages, each a module with one job:
//! - [`levelset`]: Chan-Vese level-set segmentation in HSV with colour-gradient edge weights
//!   into regions of similar colour.
//! - [`grabcut`]: colour mixture models ([`gmm`]) and iterated minimum cuts ([`maxflow`],
//!   Boykov-Kolmogorov) on the 8-connected pixel grid, seeded by the level set's regions.
//! - [`cleanup`]: small islands of the cut dropped.
//! - [`soft_edge`]: alpha from local colour lines in a thin band around the cut.
//! - [`components`]: moving components, the level-set regions inside the matte.
//! - [`thinning`] and [`skeleton`]: morphological skeletons and the alignment of a
//!   predefined skeleton (biped, quadruped, stem) to them, written as TOML.
//! - [`inpaint`]: the clean background plate behind the moving layers.
//! - [`overlay`]: a debug picture of all of the above.
//! - [`scene_pictures`]: the scene file's `matte` key at prepare time: cut-outs, aligned
//!   skeletons and the clean plate behind every moving actor cut from the background.
//!
//! [`extract_matte`] runs them in order and reports the time of each stage. Nothing here
//! sees a thread or a clock beyond that stage timing.

pub mod cleanup;
pub mod components;
pub mod gmm;
pub mod grabcut;
pub mod image;
pub mod inpaint;
pub mod levelset;
pub mod maxflow;
pub mod overlay;
pub mod scene_pictures;
pub mod skeleton;
pub mod soft_edge;
pub mod texture;
pub mod thinning;

use std::time::Instant;

pub use components::{Component, Components, NO_COMPONENT};
pub use grabcut::{GrabCutParams, GrabCutResult};
pub use image::{ColorImage, Rect};
pub use inpaint::clean_plate;
pub use levelset::{LevelSetParams, Partition, Region};
pub use scene_pictures::MattedPictures;
pub use skeleton::FittedSkeleton;

use crate::error::InputError;
use crate::raster::Pixmap;

/// Which segmentation decides the matte.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The level set alone: the regions that do not touch the rectangle's border.
    LevelSet,
    /// Plain GrabCut from the rectangle (everything inside starts as foreground).
    GrabCut,
    /// The paper's combination: GrabCut whose models start from the level-set regions.
    LevelSetGrabCut,
}

/// Settings of the whole matte pipeline.
#[derive(Clone, Debug)]
pub struct MatteParams {
    /// Which segmentation decides the matte.
    pub method: Method,
    /// Level-set settings.
    pub level_set: LevelSetParams,
    /// GrabCut settings.
    pub grabcut: GrabCutParams,
    /// Prior evidence (nats) for background that GrabCut adds to the colour terms of
    /// pixels in level-set regions touching the rectangle's border (`LevelSetGrabCut`).
    ///
    /// Measured on the composited walk frames (tests/matte_accuracy.rs): this soft prior
    /// beats starting GrabCut's labels from the level set's interior (a region that the
    /// level set merged with the background, such as dark hair against dark foliage, then
    /// never comes back) and beats a foreground prior on interior regions (fragments of a
    /// textured background are interior too).
    pub level_set_prior: f32,
    /// Width in pixels of the soft edge on each side of the cut (0 for a hard matte). One
    /// pixel: the edge of a cut-out drawn with anti-aliasing is about that wide, and a wider
    /// band re-estimates pixels from window means that a textured background makes
    /// unreliable (held-out mean IoU 0.969 with 1, 0.964 with 2, 0.960 with 3 and 0.958
    /// with 0, tests/matte_accuracy.rs).
    pub soft_band: usize,
    /// Foreground pieces apart from the largest of at most this share of the cut's area
    /// become background ([`cleanup::drop_islands`]): a bright star beside a sprite, specks
    /// of fur below a cat's chin. Measured on tests/matte_accuracy.rs's composites: 0.002 and
    /// 0.01 raise the photo mean IoU (0.9735 to 0.9736 and 0.9738), never lowering a photo's
    /// mean; 0.03 is no better than 0.01. Filling enclosed holes the same way (a flower's
    /// white centre on white) was not kept: 0.01 of the area moved the photo mean to 0.9736
    /// but lowered brick, grass and gravel by 0.001-0.002, and 0.02 to 0.2 lowered the mean
    /// (0.9723-0.9730), since a character's gaps between arm and body are holes too.
    pub island_share: f32,
}

impl Default for MatteParams {
    fn default() -> Self {
        MatteParams {
            method: Method::LevelSetGrabCut,
            level_set: LevelSetParams::default(),
            grabcut: GrabCutParams::default(),
            soft_band: 1,
            level_set_prior: 3.0,
            island_share: 0.01,
        }
    }
}

/// An alpha matte over a whole picture: 255 is the subject, 0 the background.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Matte {
    width: usize,
    height: usize,
    alpha: Vec<u8>,
}

impl Matte {
    /// Wraps alpha values; `None` if the length does not match the size.
    pub fn new(width: usize, height: usize, alpha: Vec<u8>) -> Option<Self> {
        (alpha.len() == width * height).then_some(Matte {
            width,
            height,
            alpha,
        })
    }

    /// The alpha channel of a picture (for comparing with a known matte).
    pub fn from_alpha(picture: &Pixmap) -> Self {
        Matte {
            width: picture.width() as usize,
            height: picture.height() as usize,
            alpha: picture.data().chunks_exact(4).map(|p| p[3]).collect(),
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Alpha per pixel, row-major.
    pub fn alpha(&self) -> &[u8] {
        &self.alpha
    }

    /// Pixels with alpha at least `threshold`.
    pub fn mask(&self, threshold: u8) -> Vec<bool> {
        self.alpha.iter().map(|&a| a >= threshold).collect()
    }

    /// Intersection over union of the two mattes' silhouettes (alpha >= 128); 1 when both
    /// are empty.
    pub fn iou(&self, other: &Matte) -> f64 {
        let (mut inter, mut union) = (0usize, 0usize);
        for (&a, &b) in self.alpha.iter().zip(&other.alpha) {
            let (a, b) = (a >= 128, b >= 128);
            inter += (a && b) as usize;
            union += (a || b) as usize;
        }
        if union == 0 {
            1.0
        } else {
            inter as f64 / union as f64
        }
    }

    /// The picture with this matte as its alpha: the cut-out that later stages animate.
    pub fn cut_out(&self, picture: &ColorImage) -> Pixmap {
        let mut straight = Vec::with_capacity(self.alpha.len() * 4);
        for (c, &a) in picture.pixels().iter().zip(&self.alpha) {
            straight.extend_from_slice(&[
                image::to_byte(c[0]),
                image::to_byte(c[1]),
                image::to_byte(c[2]),
                a,
            ]);
        }
        Pixmap::from_straight(self.width as u32, self.height as u32, straight).expect("w*h*4 bytes")
    }
}

/// How long one stage took.
#[derive(Clone, Debug)]
pub struct StageTiming {
    /// Stage name, e.g. `level set`.
    pub stage: &'static str,
    /// Wall time in seconds.
    pub seconds: f64,
    /// A short note (iterations, regions), for progress output.
    pub note: String,
}

/// Everything the matte pipeline produced.
#[derive(Clone, Debug)]
pub struct MatteOutcome {
    /// The matte over the whole picture.
    pub matte: Matte,
    /// The level-set partition of the rectangle (absent for plain GrabCut).
    pub partition: Option<Partition>,
    /// GrabCut's run, when it ran.
    pub grabcut: Option<GrabCutResult>,
    /// Time per stage, in order.
    pub timings: Vec<StageTiming>,
}

/// Runs the matte pipeline on `rect` of `img`, calling `on_stage` as each stage ends (for
/// progress output). `rect` must lie inside the picture (see [`Rect::validate`]).
///
/// Fails when the rectangle leaves nothing to learn the background from (plain GrabCut on
/// the whole picture), or when no segmentation finds any foreground.
pub fn extract_matte(
    img: &ColorImage,
    rect: Rect,
    params: &MatteParams,
    on_stage: &mut dyn FnMut(&StageTiming),
) -> Result<MatteOutcome, InputError> {
    let mut timings = Vec::new();
    let mut record = |stage: &'static str, start: Instant, note: String| {
        let t = StageTiming {
            stage,
            seconds: start.elapsed().as_secs_f64(),
            note,
        };
        on_stage(&t);
        timings.push(t);
    };

    let partition = if params.method == Method::GrabCut {
        None
    } else {
        let t = Instant::now();
        let p = levelset::segment(img, rect, &params.level_set);
        let interior = p.regions().iter().filter(|r| !r.touches_border).count();
        record(
            "level set",
            t,
            format!("{} regions, {interior} off the border", p.regions().len()),
        );
        Some(p)
    };

    let (foreground, grabcut) = match (params.method, &partition) {
        (Method::LevelSet, Some(p)) => (p.interior_mask(), None),
        _ => {
            let t = Instant::now();
            let initial = vec![true; rect.area()];
            let bias: Option<Vec<f32>> = partition.as_ref().map(|p| {
                p.interior_mask()
                    .iter()
                    .map(|&inside| if inside { 0.0 } else { -params.level_set_prior })
                    .collect()
            });
            // The border prior assumes the rectangle encloses the subject; when the subject
            // runs off the rectangle (a tree crown cut by it) the prior can empty the
            // foreground, and plain GrabCut decides instead.
            let with_prior =
                grabcut::grabcut(img, rect, &initial, bias.as_deref(), &params.grabcut)
                    .filter(|r| r.foreground.contains(&true));
            let prior_used = with_prior.is_some() && bias.is_some();
            let res = match with_prior {
                Some(r) => r,
                None => grabcut::grabcut(img, rect, &initial, None, &params.grabcut).ok_or_else(
                    || {
                        InputError::value(
                            "--rect",
                            "the rectangle leaves no background to learn from; draw it inside \
                             the picture around the subject",
                        )
                    },
                )?,
            };
            record(
                "grabcut",
                t,
                format!(
                    "{} iterations (coarse factor {}), changes {:?}{}",
                    res.iterations,
                    res.coarse_factor,
                    res.changes,
                    if partition.is_some() && !prior_used {
                        ", level-set prior dropped"
                    } else {
                        ""
                    }
                ),
            );
            (res.foreground.clone(), Some(res))
        }
    };
    if !foreground.contains(&true) {
        return Err(InputError::value(
            "--rect",
            "no foreground found inside the rectangle",
        ));
    }

    let mut foreground = foreground;
    let (rw, rh) = (rect.w as usize, rect.h as usize);
    cleanup::drop_islands(&mut foreground, rw, rh, params.island_share);
    let t = Instant::now();
    let local = soft_edge::soft_alpha(img, rect, &foreground, params.soft_band);
    let (rx, ry) = (rect.x as usize, rect.y as usize);
    let mut alpha = vec![0u8; img.width() * img.height()];
    for y in 0..rh {
        alpha[(ry + y) * img.width() + rx..][..rw].copy_from_slice(&local[y * rw..][..rw]);
    }
    record("soft edge", t, format!("band {} px", params.soft_band));

    Ok(MatteOutcome {
        matte: Matte {
            width: img.width(),
            height: img.height(),
            alpha,
        },
        partition,
        grabcut,
        timings,
    })
}
