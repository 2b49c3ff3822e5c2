//! `inbetween new DIR --poses A B [C ...] [--cycle loop] [--prop P]... [--background P]`: a
//! scene folder that plays at once, from pictures alone.

use std::path::PathBuf;

use inbetween::author::new_scene::{self, CutOut, NewScene};
use inbetween::matte::image::Rect;
use inbetween::scene::Cycle;

/// `--cycle`'s value (of `new` and `eval`).
pub fn parse_cycle(text: &str) -> Result<Cycle, String> {
    Cycle::parse(text).ok_or_else(|| format!("`{text}` is not a cycle (use loop or pingpong)"))
}

/// Arguments of `new`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene folder to make (refused when it exists, unless --force).
    pub dir: PathBuf,
    /// The character's key poses in order: pose A and pose B, or a longer sequence such as
    /// the eight drawings of a walk (pictures with alpha).
    #[arg(long, num_args = 2.., value_name = "POSE", required = true)]
    pub poses: Vec<PathBuf>,
    /// How the poses follow each other: `pingpong` (to the last and back) or `loop` (round
    /// to the first again, as a walk cycle). Default: pingpong for two poses, loop for more.
    #[arg(long, value_name = "loop|pingpong", value_parser = parse_cycle)]
    pub cycle: Option<Cycle>,
    /// A prop: one picture that sways about the bottom centre of what it draws (repeat
    /// the flag for more props).
    #[arg(long = "prop", value_name = "PICTURE")]
    pub props: Vec<PathBuf>,
    /// A picture scaled to fill the canvas behind everything.
    #[arg(long, value_name = "PICTURE")]
    pub background: Option<PathBuf>,
    /// Cut the subject out of pose and prop pictures that have no alpha (JPEG photos,
    /// opaque PNGs) with an automatic matte, instead of refusing them.
    #[arg(long)]
    pub matte: bool,
    /// With --matte: the rectangle x,y,w,h (pose A's pixels) around the character, from
    /// which its matte starts; default: the whole picture.
    #[arg(long, requires = "matte")]
    pub rect: Option<String>,
    /// Replace the scene in DIR even though it exists (files of the same names are replaced,
    /// the others kept; nothing changes unless the new scene validates).
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub memory: super::MemoryArgs,
}

/// Builds the folder beside its place and validates the scene there exactly as `check`
/// does; only a scene `play` accepts is moved into place.
pub fn run(args: Args) -> anyhow::Result<()> {
    let matte = match (args.matte, &args.rect) {
        (false, _) => CutOut::Refuse,
        (true, None) => CutOut::Matte(None),
        (true, Some(text)) => {
            let r = Rect::parse(text, "--rect")?;
            CutOut::Matte(Some([r.x, r.y, r.w, r.h]))
        }
    };
    let cycle = args.cycle.unwrap_or(match args.poses.len() {
        2 => Cycle::PingPong,
        _ => Cycle::Loop,
    });
    let request = NewScene {
        poses: args.poses,
        cycle,
        props: args.props,
        background: args.background,
        matte,
    };
    let max_memory = args.memory.max_memory;
    let (scene_file, (scene, _)) = new_scene::create(
        &args.dir,
        &request,
        args.force,
        |staged: &std::path::Path| super::check::validate(staged, max_memory),
    )?;
    println!(
        "{}: canvas {} x {}, {} actor(s)\n  play it:    inbetween play {0}\n  arrange it: inbetween edit {0}",
        scene_file.display(),
        scene.size[0],
        scene.size[1],
        scene.actors.len()
    );
    Ok(())
}
