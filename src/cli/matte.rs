//! `inbetween matte PICTURE`: cuts the subject out of a picture that has no alpha, printing
//! each stage's time, and optionally writes the moving components, a fitted skeleton (TOML)
//! and a clean background plate.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Args, ValueEnum};

use inbetween::error::InputError;
use inbetween::matte::overlay::debug_overlay;
use inbetween::matte::{
    ColorImage, Components, MatteParams, Method, NO_COMPONENT, Rect, StageTiming, clean_plate,
    extract_matte, skeleton,
};
use inbetween::raster::{Pixmap, load_picture};
use inbetween::scene::SkeletonTemplate;

/// Arguments of `inbetween matte`.
#[derive(Args, Debug)]
pub struct MatteArgs {
    /// The picture (PNG or JPEG); any alpha it has is ignored.
    pub picture: PathBuf,
    /// The rectangle around the subject, `x,y,w,h` in pixels; everything outside it is
    /// background. Default: the whole picture less a thin frame at its edges (1/50 of the
    /// shorter side), from which the background is learnt.
    #[arg(long)]
    pub rect: Option<String>,
    /// Where to write the cut-out: the picture with the matte as its alpha (PNG).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Which segmentation decides the matte.
    #[arg(long, value_enum, default_value = "both")]
    pub method: MethodArg,
    /// Write a debug overlay (regions, matte edge, rectangle, skeleton) to this PNG.
    #[arg(long)]
    pub debug: Option<PathBuf>,
    /// Write the moving components to this PNG (one colour each) and list them.
    #[arg(long)]
    pub components: Option<PathBuf>,
    /// Write a skeleton aligned to the matte to this TOML file (see --template).
    #[arg(long)]
    pub skeleton: Option<PathBuf>,
    /// The predefined skeleton to align: biped, quadruped or stem.
    #[arg(long, default_value = "biped")]
    pub template: String,
    /// Write the clean background plate (the subject inpainted away) to this PNG.
    #[arg(long)]
    pub clean_plate: Option<PathBuf>,
}

/// The `--method` values.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum MethodArg {
    /// The level set alone.
    Levelset,
    /// GrabCut from the rectangle alone.
    Grabcut,
    /// GrabCut with the level set's regions as a prior (the paper's method).
    Both,
}

fn print_stage(t: &StageTiming) {
    eprintln!("  {:<12} {:>8.3} s  {}", t.stage, t.seconds, t.note);
}

/// Runs `inbetween matte`.
pub fn run(args: MatteArgs) -> anyhow::Result<()> {
    let total = Instant::now();
    let picture = load_picture(&args.picture)?;
    let img = ColorImage::from_pixmap(&picture);
    let (w, h) = (img.width(), img.height());
    let rect = match &args.rect {
        Some(text) => Rect::parse(text, "--rect")?.validate(w, h, "--rect")?,
        None => Rect::inside_border(w, h),
    };
    let template = SkeletonTemplate::parse(&args.template).ok_or_else(|| {
        InputError::value(
            "--template",
            format!(
                "unknown template `{}`; use biped, quadruped or stem",
                args.template
            ),
        )
    })?;
    let method = match args.method {
        MethodArg::Levelset => Method::LevelSet,
        MethodArg::Grabcut => Method::GrabCut,
        MethodArg::Both => Method::LevelSetGrabCut,
    };
    let params = MatteParams {
        method,
        ..MatteParams::default()
    };
    eprintln!(
        "matte of {} ({w} x {h}), rectangle {},{},{},{}",
        args.picture.display(),
        rect.x,
        rect.y,
        rect.w,
        rect.h
    );
    let outcome = extract_matte(&img, rect, &params, &mut print_stage)?;
    save(&outcome.matte.cut_out(&img), &args.output)?;

    let needs_regions = args.components.is_some();
    if needs_regions && outcome.partition.is_none() {
        return Err(InputError::value(
            "--components",
            "components come from the level set's regions; use --method both or levelset",
        )
        .into());
    }
    if let (Some(path), Some(partition)) = (&args.components, &outcome.partition) {
        let t = Instant::now();
        let comps = Components::of_subject(partition, &outcome.matte);
        print_stage(&StageTiming {
            stage: "components",
            seconds: t.elapsed().as_secs_f64(),
            note: format!("{} components", comps.parts().len()),
        });
        for (id, c) in comps.parts().iter().enumerate() {
            eprintln!(
                "    component {id}: {} px, box {},{},{},{}, centroid ({:.0}, {:.0})",
                c.area, c.bbox.x, c.bbox.y, c.bbox.w, c.bbox.h, c.centroid[0], c.centroid[1]
            );
        }
        save(&component_picture(&comps), path)?;
    }

    let mut fitted = None;
    if let Some(path) = &args.skeleton {
        let t = Instant::now();
        let mask = outcome.matte.mask(128);
        let aligned = skeleton::align_checked(template, &mask, w, h)
            .context("the matte is empty: no skeleton to align")?;
        print_stage(&StageTiming {
            stage: "skeleton",
            seconds: t.elapsed().as_secs_f64(),
            note: aligned.describe(),
        });
        if !aligned.supported() {
            eprintln!(
                "warning: the matte's shape does not fully support the {} template ({}): \
                 check the joints in {} before using it",
                template.name(),
                aligned.describe(),
                path.display()
            );
        }
        inbetween::atomic_file::write_atomically(path, aligned.skeleton.to_toml().as_bytes())
            .map_err(|e| InputError::file(path, format!("cannot write: {e}")))?;
        fitted = Some(aligned.skeleton);
    }

    if let Some(path) = &args.clean_plate {
        let t = Instant::now();
        let covered: Vec<bool> = outcome.matte.alpha().iter().map(|&a| a > 0).collect();
        let plate = clean_plate(&img, &covered, 2, 5);
        print_stage(&StageTiming {
            stage: "clean plate",
            seconds: t.elapsed().as_secs_f64(),
            note: format!("{} px filled", covered.iter().filter(|&&c| c).count()),
        });
        save(&plate.to_pixmap(), path)?;
    }

    if let Some(path) = &args.debug {
        let overlay = debug_overlay(
            &img,
            rect,
            &outcome.matte,
            outcome.partition.as_ref(),
            fitted.as_ref(),
        );
        save(&overlay, path)?;
    }
    eprintln!("  {:<12} {:>8.3} s", "total", total.elapsed().as_secs_f64());
    Ok(())
}

fn save(p: &Pixmap, path: &std::path::Path) -> anyhow::Result<()> {
    p.save_png(path)
}

/// One distinct colour per component, transparent background.
fn component_picture(c: &Components) -> Pixmap {
    let mut data = Vec::with_capacity(c.labels().len() * 4);
    for &l in c.labels() {
        if l == NO_COMPONENT {
            data.extend_from_slice(&[0, 0, 0, 0]);
        } else {
            // Golden-angle hues keep neighbouring labels apart.
            let hue = (l as f32 * 137.508).rem_euclid(360.0) / 60.0;
            let x = 1.0 - (hue.rem_euclid(2.0) - 1.0).abs();
            let (r, g, b) = match hue as u32 {
                0 => (1.0, x, 0.0),
                1 => (x, 1.0, 0.0),
                2 => (0.0, 1.0, x),
                3 => (0.0, x, 1.0),
                4 => (x, 0.0, 1.0),
                _ => (1.0, 0.0, x),
            };
            data.extend_from_slice(&[(r * 230.0) as u8, (g * 230.0) as u8, (b * 230.0) as u8, 255]);
        }
    }
    Pixmap::from_premultiplied(c.width() as u32, c.height() as u32, data).expect("w*h*4 bytes")
}
