//! `srdh bake`

use super::bake_config::ConfigArgs;
use super::SceneArg;
use crate::output::outln;
use anyhow::Context;
use srdh_build::atomic::remove_stale_temporaries;
use srdh_build::auto::{self, AutoReport};
use srdh_build::bake::{bake_timed, bake_with_rays_timed, Method};
use srdh_build::blob::{check_fits, write_blob};
use srdh_build::provenance::{self, Provenance};
use srdh_build::rayfile::read_rays;
use srdh_build::scene::{Camera, Light, Scene, SceneFile, ValueError};
use srdh_build::tree::Bvh;
use srdh_core::{Kernel, Triangle};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Temporaries of the output unchanged for this long are left by killed
/// bakes (a live write keeps changing its own), and removed.
const STALE_TEMPORARY_AGE: Duration = Duration::from_secs(600);

/// Bake a scene into a blob (the long help is on `Command::Bake`).
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: SceneArg,
    /// Where to write the blob: a file is replaced atomically (a symbolic
    /// link's target is), a character device or FIFO such as `/dev/null` is
    /// written into; never one of the inputs.
    #[arg(short, long)]
    output: PathBuf,
    /// Train on these rays instead of a pre-render (ordered, srdh, auto): one or
    /// more `*.rays` files, e.g. a renderer's own representative shadow
    /// rays, or the pre-renders of several views (`srdh rays` of each); the
    /// bake trains on their union, in the order given.
    #[arg(long, value_name = "RAYS", num_args = 1.., conflicts_with = "train_res")]
    train_rays: Vec<PathBuf>,
    /// The camera of the training pre-render (ordered, srdh), in place of
    /// the scene's: `EX,EY,EZ,TX,TY,TZ`, eye and target, optionally
    /// followed by `UX,UY,UZ`, the up hint (default +y); the field of view
    /// is 60°. Without it a bare mesh is seen from its default view: at the
    /// centre of its bounding box from in front (+z) and above, r·(0, 1, 2)
    /// away where r is half the box's diagonal, so the whole mesh is in
    /// view (an interior is then seen from outside: give it a camera).
    #[arg(
        long,
        value_name = "EYE,TARGET[,UP]",
        value_parser = parse_camera,
        allow_hyphen_values = true,
        conflicts_with = "train_rays"
    )]
    camera: Option<Camera>,
    /// A light of the training pre-render (ordered, srdh), in place of the
    /// scene's; repeat for several. `X,Y,Z` is a point light,
    /// `CX,CY,CZ,UX,UY,UZ,VX,VY,VZ` a quad light: a corner and two edges.
    #[arg(
        long = "light",
        value_name = "X,Y,Z",
        value_parser = parse_light,
        allow_hyphen_values = true,
        conflicts_with = "train_rays"
    )]
    lights: Vec<Light>,
    /// Also print what the SRDH build weighed: each tree top it shaped and
    /// kernel set it shaped with, and their training costs.
    #[arg(short, long)]
    verbose: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

/// Which child a kernel visits first, in words.
fn first_child(kernel: Kernel) -> &'static str {
    match kernel {
        Kernel::LeftFirst => "low (left-first)",
        Kernel::RightFirst => "high (right-first)",
        Kernel::FrontToBack => "nearer (front-to-back)",
        Kernel::BackToFront => "farther (back-to-front)",
    }
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut inputs = args.scene.files()?;
    for path in &args.train_rays {
        super::check_input(path)?;
        inputs.push(path.clone());
    }
    super::check_output(
        &args.output,
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    )?;
    let given_rays = !args.train_rays.is_empty();
    let config = args.config.config(given_rays)?;
    if config.method == Method::Sah && (args.camera.is_some() || !args.lights.is_empty()) {
        anyhow::bail!(
            "--camera and --light set the training pre-render of a trained bake; --method sah renders no rays"
        );
    }
    let start = Instant::now();
    let file = args.scene.load_file()?;
    let train_rays = union_of(&args.train_rays)?;
    let load_s = start.elapsed().as_secs_f64();
    let file_renders = file.camera.is_some() && !file.lights.is_empty();
    let default_view = args.camera.is_none() && file.camera.is_none();
    let renders = train_rays.is_none() && config.method != Method::Sah;
    let input = if renders {
        let scene = pre_render_scene(file, args)?;
        // Auto renders its validation pre-render too.
        let largest = match config.method {
            Method::Auto => config.train_res.max(auto::VALIDATION_RES + 1),
            _ => config.train_res,
        };
        super::check_render("--train-res", largest, scene.lights.len())?;
        BakeInput::Render(scene)
    } else {
        BakeInput::Given(file.triangles)
    };
    // Fail now rather than after the build if even the smallest tree with
    // such leaves (⌈n / max_leaf⌉ of them) cannot fit the format.
    let max_leaf = config.srdh.sah.max_leaf_size;
    let triangles = input.triangles().len();
    let leaves = triangles.div_ceil(max_leaf.max(1) as usize);
    let wide = srdh_build::wide::fewest_wide_nodes(leaves);
    let counts = srdh_core::blob::PayloadCounts {
        wide,
        nodes: (2 * leaves).saturating_sub(1),
        triangles,
        ids: triangles,
        provenance: 0,
    };
    check_fits(counts).with_context(|| {
        format!(
            "{}: {triangles} triangles are too many for one blob with leaves of at most {max_leaf} triangles",
            args.scene.describe(),
        )
    })?;
    for stale in remove_stale_temporaries(&args.output, STALE_TEMPORARY_AGE).unwrap_or_default() {
        outln!("removed {}, left by an interrupted write", stale.display());
    }
    let start = Instant::now();
    let (mut bvh, times) = match (&input, &train_rays) {
        (BakeInput::Render(scene), _) => bake_timed(scene, &config),
        // `--method sah` reads no rays.
        (BakeInput::Given(triangles), rays) => {
            bake_with_rays_timed(triangles, rays.as_deref().unwrap_or_default(), &config)
        }
    }
    .context("bake failed")?;
    let bake_s = start.elapsed().as_secs_f64();
    let default_camera = match &input {
        BakeInput::Render(scene) if default_view => Some(scene.camera),
        _ => None,
    };
    drop(input);
    record_options(&mut bvh, args);
    let start = Instant::now();
    write_blob(&args.output, &bvh)?;
    let write_s = start.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&args.output)
        .with_context(|| format!("cannot read {} back", args.output.display()))?
        .len();
    let inner = bvh.nodes().iter().filter(|n| !n.is_leaf()).count();
    // What the blob holds: auto's choice is baked as its explicit method is.
    let kept = times.auto.as_ref().map(|report| report.kept().candidate);
    let baked = kept.map_or(config, |candidate| candidate.as_bake(&config));
    let trained = baked.method != Method::Sah;
    let what = match baked.method {
        Method::Sah => format!(
            "an SAH tree, every node visiting its {} child first",
            first_child(baked.srdh.sah.kernel)
        ),
        Method::Ordered => format!(
            "the SAH tree, each node's child order chosen from {} training shadow rays",
            times.train_rays
        ),
        Method::Srdh | Method::Auto => format!(
            "an SRDH tree: its shape and child orders fitted to {} training shadow rays",
            times.train_rays
        ),
    };
    let what = match kept {
        Some(candidate) => format!("auto chose {}, {what}", candidate.name()),
        None => what,
    };
    outln!(
        "baked {} into {} ({}): {what}",
        args.scene.describe(),
        args.output.display(),
        super::human_bytes(bytes)
    );
    outln!(
        "  {} triangles, {} nodes ({inner} inner, {} leaves), at most {} levels deep",
        bvh.triangles().len(),
        bvh.nodes().len(),
        bvh.nodes().len() - inner,
        bvh.depth()
    );
    if let Some(report) = &times.auto {
        print_auto(report)?;
    }
    if trained {
        let source = match (&times.auto, given_rays) {
            (_, true) => format!("training rays from {}", list_paths(&args.train_rays)),
            (Some(report), false) => {
                let res = report.levels[report.kept_level]
                    .train_res
                    .unwrap_or(config.train_res);
                format!(
                    "training rays from the {res}×{res} pre-render{}",
                    camera_note(default_camera)
                )
            }
            (None, false) => format!(
                "training rays from the {0}×{0} pre-render{1}",
                config.train_res,
                camera_note(default_camera)
            ),
        };
        outln!(
            "  {source}: {} rays, {} of them blocked by a triangle",
            times.train_rays,
            times.train_rays_occluded
        );
    }
    let per_ray = 1.0 / times.train_rays.max(1) as f64;
    if let Some((restructured, sah_tree)) = times.top_kept.as_ref().and_then(|c| c.against_sah_tree) {
        let kept = if times.top_kept.as_ref().is_some_and(|c| c.kept_sah_tree) {
            "kept the SAH tree with chosen orders (as --method ordered bakes it): here the cheaper"
        } else {
            "kept the SRDH tree"
        };
        outln!(
            "  box + triangle tests per training ray: {:.2} in the SRDH tree, {:.2} in the SAH tree with chosen orders; {kept}",
            restructured * per_ray,
            sah_tree * per_ray,
        );
    }
    let mut took = format!(
        "took {:.2} s: load {load_s:.2} s, SAH build {:.2} s",
        load_s + bake_s + write_s,
        times.sah_s
    );
    if config.method != Method::Sah {
        if !given_rays {
            took.push_str(&format!(", training render {:.2} s", times.train_rays_s));
        }
        took.push_str(&format!(
            ", all-hits trace {:.2} s, {} {:.2} s",
            times.all_hits_s,
            match config.method {
                Method::Ordered => "kernel choice",
                Method::Auto => "the candidates' builds and pricing",
                _ => "SRDH build",
            },
            times.final_s
        ));
    }
    took.push_str(&format!(", write {write_s:.2} s"));
    outln!("{took}");
    if args.verbose {
        if let Some(choice) = &times.top_kept {
            // Each candidate's training cost, so the margin the choice rested on shows.
            outln!(
                "tree tops shaped (hit price exponent and estimate: box + triangle tests per training ray): {}; kept {}",
                per_training_ray(choice.shaped.iter().copied(), per_ray),
                choice.kept
            );
            if !choice.by_kernel_set.is_empty() {
                outln!(
                    "kernel sets shaped with (tests per training ray after the kernel re-choice): {}; kept {}",
                    per_training_ray(
                        choice.by_kernel_set.iter().map(|&(set, c)| (set.name(), c)),
                        per_ray
                    ),
                    choice.shaped_with.name()
                );
            }
        }
    }
    match args.scene.path().filter(|_| file_renders) {
        Some(scene) => outln!(
            "next: srdh info {0}, or see its cost per pixel: srdh render {1} {0} -o {2}.png",
            args.output.display(),
            scene.display(),
            args.output
                .file_stem()
                .map_or_else(|| "cost".into(), |s| s.to_string_lossy())
        ),
        None => outln!(
            "next: srdh info {0}, or srdh trace {0} RAYS (rays from: srdh rays SCENE -o RAYS)",
            args.output.display()
        ),
    }
    // Auto may keep the SAH tree for such rays: its training set counts too.
    let blocked = times
        .auto
        .iter()
        .flat_map(|report| report.levels.iter().map(|l| l.train_rays_occluded))
        .fold(times.train_rays_occluded, usize::max);
    if given_rays && blocked == 0 {
        eprintln!(
            "srdh: warning: no ray of {} hits a triangle of {}, so none tells the build where the occluders are (rays of another scene?)",
            list_paths(&args.train_rays),
            args.scene.describe()
        );
    }
    Ok(())
}

/// Add to the blob's provenance what only the command line knows: the
/// preset and the options given over it, and the training rays' files.
fn record_options(bvh: &mut Bvh, args: &Args) {
    let given_rays = !args.train_rays.is_empty();
    let mut record = Provenance::parse(bvh.provenance());
    if given_rays {
        if let Some(training) = record.get(provenance::TRAINING).map(str::to_owned) {
            // File names only: a blob should not carry the baking machine's paths.
            let names: Vec<PathBuf> = args
                .train_rays
                .iter()
                .map(|p| p.file_name().map_or_else(|| p.clone(), PathBuf::from))
                .collect();
            record.set(
                provenance::TRAINING,
                format!("{training} (in {})", list_paths(&names)),
            );
        }
    }
    record.push(provenance::PRESET, args.config.preset_line(given_rays));
    bvh.set_provenance(record.to_text());
}

/// Auto's candidates per training set, their cost on the validation rays,
/// and why the kept one.
fn print_auto(report: &AutoReport) -> anyhow::Result<()> {
    let validation = match report.validation {
        auto::Validation::PreRender { res, seed } => {
            format!("the {res}×{res} pre-render (seed {seed}), sharing no pixel with a training one")
        }
        auto::Validation::Given => "given".to_owned(),
        auto::Validation::Split => "split off the given rays".to_owned(),
    };
    outln!(
        "  auto: box + triangle tests per validation ray ({} rays, {validation}); a richer candidate must save more than {:.2}:",
        report.validation_rays,
        report.margin_per_ray
    );
    let mut header = format!("    {:<10} {:>8}", "training", "rays");
    for c in &report.levels[0].candidates {
        header.push_str(&format!(" {:>9}", c.candidate.name()));
    }
    outln!("{header}  kept");
    for (i, level) in report.levels.iter().enumerate() {
        let from = level
            .train_res
            .map_or_else(|| "given".to_owned(), |r| format!("{r}×{r}"));
        let mut line = format!("    {from:<10} {:>8}", level.train_rays);
        for c in &level.candidates {
            line.push_str(&format!(" {:>9.2}", c.cost_per_ray));
        }
        let mark = if i == report.kept_level { "  <- kept" } else { "" };
        outln!("{line}  {}{mark}", level.kept().candidate.name());
    }
    outln!("  why: {}", report.model_reason());
    if let Some(reason) = report.resolution_reason() {
        outln!("  why {reason}");
    }
    Ok(())
}

/// What a bake builds from: the scene its pre-render renders, or triangles
/// alone (given training rays, or `--method sah`).
enum BakeInput {
    Render(Scene),
    Given(Vec<Triangle>),
}

impl BakeInput {
    fn triangles(&self) -> &[Triangle] {
        match self {
            BakeInput::Render(scene) => &scene.triangles,
            BakeInput::Given(triangles) => triangles,
        }
    }
}

/// Why a bake cannot render its training rays.
#[derive(Debug, thiserror::Error)]
pub enum PreRenderError {
    /// Neither the scene nor `--camera` gives a camera.
    #[error(
        "{scene} gives no camera to render training rays from: give --camera EYE,TARGET{}, or --train-rays FILE to train on given rays",
        if *.no_lights { " and --light X,Y,Z" } else { "" }
    )]
    Camera {
        /// The scene, for the message.
        scene: String,
        /// Whether it gives no lights either.
        no_lights: bool,
    },
    /// Neither the scene nor `--light` gives a light.
    #[error(
        "{scene} gives no lights to render training shadow rays to: give --light X,Y,Z, or --train-rays FILE to train on given rays"
    )]
    Lights {
        /// The scene, for the message.
        scene: String,
    },
    /// The default view of a bare mesh does not exist.
    #[error("{scene}: no default view of the mesh (give --camera): {source}")]
    DefaultView {
        /// The scene, for the message.
        scene: String,
        /// Why.
        source: ValueError,
    },
}

/// The scene the training pre-render renders: the file's triangles, seen by
/// `--camera` or the file's camera (a bare mesh's default view), lit by
/// `--light` or the file's lights.
fn pre_render_scene(file: SceneFile, args: &Args) -> Result<Scene, PreRenderError> {
    let scene = args.scene.describe();
    let lights = if args.lights.is_empty() {
        file.lights
    } else {
        args.lights.clone()
    };
    let camera = match (args.camera, file.camera) {
        (Some(camera), _) | (None, Some(camera)) => camera,
        (None, None) if args.scene.is_bare_mesh() => {
            Camera::framing(&file.triangles).map_err(|source| PreRenderError::DefaultView {
                scene: scene.clone(),
                source,
            })?
        }
        (None, None) => {
            return Err(PreRenderError::Camera {
                scene,
                no_lights: lights.is_empty(),
            })
        }
    };
    if lights.is_empty() {
        return Err(PreRenderError::Lights { scene });
    }
    Ok(Scene {
        triangles: file.triangles,
        camera,
        lights,
    })
}

/// The numbers of a comma-separated list.
fn numbers(text: &str) -> Result<Vec<f64>, String> {
    text.split(',')
        .map(|n| {
            n.trim()
                .parse::<f64>()
                .map_err(|_| format!("{:?} is not a number", n.trim()))
        })
        .collect()
}

/// `--camera EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ]`.
fn parse_camera(text: &str) -> Result<Camera, String> {
    let n = numbers(text)?;
    let up = match n.len() {
        6 => Camera::DEFAULT_UP,
        9 => [n[6], n[7], n[8]],
        count => {
            return Err(format!(
                "{count} numbers: a camera is EX,EY,EZ,TX,TY,TZ (eye and target), optionally followed by UX,UY,UZ (the up hint)"
            ))
        }
    };
    Camera::new(
        [n[0], n[1], n[2]],
        [n[3], n[4], n[5]],
        up,
        Camera::DEFAULT_FOV_Y_DEG,
    )
    .map_err(|e| {
        if e.field == "up" && n.len() == 6 {
            "the view is vertical, along the default up hint +y: add UX,UY,UZ, another up hint".to_owned()
        } else {
            e.to_string()
        }
    })
}

/// `--light X,Y,Z` or `--light CX,CY,CZ,UX,UY,UZ,VX,VY,VZ`.
fn parse_light(text: &str) -> Result<Light, String> {
    let n = numbers(text)?;
    match n.len() {
        3 => Light::point([n[0], n[1], n[2]]),
        9 => Light::quad([n[0], n[1], n[2]], [n[3], n[4], n[5]], [n[6], n[7], n[8]]),
        count => {
            return Err(format!(
                "{count} numbers: a point light is X,Y,Z, a quad light CX,CY,CZ,UX,UY,UZ,VX,VY,VZ (a corner and two edges)"
            ))
        }
    }
    .map_err(|e| e.to_string())
}

/// `(x, y, z)`, for messages.
fn point(p: [f64; 3]) -> String {
    format!("({:.4}, {:.4}, {:.4})", p[0], p[1], p[2])
}

/// ` (camera at … looking at …)` for a bare mesh's default view, else empty.
fn camera_note(camera: Option<Camera>) -> String {
    camera.map_or_else(String::new, |c| {
        format!(" (camera at {} looking at {})", point(c.eye), point(c.target))
    })
}

/// The rays of every file of `paths`, one after another: the union a bake
/// trains on (`None` for no file: the bake renders its own).
fn union_of(paths: &[PathBuf]) -> anyhow::Result<Option<Vec<srdh_core::Ray>>> {
    if paths.is_empty() {
        return Ok(None);
    }
    let mut rays = Vec::new();
    for path in paths {
        rays.extend(read_rays(path)?);
    }
    if u32::try_from(rays.len()).is_err() {
        anyhow::bail!(
            "--train-rays: {} rays in all, more than the {} a ray set holds",
            rays.len(),
            u32::MAX
        );
    }
    Ok(Some(rays))
}

/// `A`, `A and B`, `A, B and C`: the paths for messages.
fn list_paths(paths: &[PathBuf]) -> String {
    let shown: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    match shown.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}

/// `NAME COST, NAME COST, …`: each candidate's summed training cost, per ray,
/// to two decimals.
fn per_training_ray<N: std::fmt::Display>(costs: impl Iterator<Item = (N, f64)>, per_ray: f64) -> String {
    let listed: Vec<String> = costs
        .map(|(name, cost)| format!("{name} {:.2}", cost * per_ray))
        .collect();
    listed.join(", ")
}
