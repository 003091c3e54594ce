//! One module per subcommand, plus what they share.

pub mod bake;
pub mod bake_config;
pub mod bench;
pub mod chart;
pub mod compare;
pub mod demo;
pub mod info;
pub mod rays;
pub mod refit;
pub mod render;
pub mod stability;
pub mod trace;

use anyhow::{bail, Context};
use memmap2::Mmap;
use srdh_build::scene::{MeshFormat, Scene, SceneFile};
use srdh_build::srdh::SrdhConfig;
use srdh_eval::bench::BenchConfig;
use srdh_eval::procedural::ProceduralSpec;
use std::fs::File;
use std::path::{Path, PathBuf};

/// Largest N of an N×N render: pixels are numbered `py·N + px` in a `u32`.
pub const MAX_RES: u32 = 65_535;

/// The parser of every `--res`-like option: 1 ..= [`MAX_RES`].
pub fn resolution() -> clap::builder::RangedI64ValueParser<u32> {
    clap::value_parser!(u32).range(1..=i64::from(MAX_RES))
}

/// Check that an N×N render of a scene with `lights` lights cannot make
/// more shadow rays than a ray set holds (`u32::MAX`: the `*.rays` count, and
/// how the builders number training rays).
pub fn check_render(option: &str, res: u32, lights: usize) -> anyhow::Result<()> {
    let most = u64::from(res) * u64::from(res) * lights as u64;
    if most > u64::from(u32::MAX) {
        bail!(
            "{option} {res}: a {res}×{res} render with {lights} light{} can make up to {most} shadow rays, more than the {} a ray set holds",
            if lights == 1 { "" } else { "s" },
            u32::MAX
        );
    }
    Ok(())
}

/// Most threads `--threads` may ask for: far more than any machine has cores,
/// far fewer than make thread creation fail (which std reports by aborting).
pub const MAX_THREADS: usize = 1024;

/// The parser of `--threads`: 1 ..= [`MAX_THREADS`].
pub fn thread_count(text: &str) -> Result<usize, String> {
    match at_least_one(text)? {
        n if n > MAX_THREADS => Err(format!("at most {MAX_THREADS} threads")),
        n => Ok(n),
    }
}

/// The parser of counts that must be at least one.
pub fn at_least_one(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("must be at least 1".to_owned()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

/// Where a scene comes from: a `scene.toml` or a generator (exactly one).
#[derive(clap::Args)]
#[group(required = true, multiple = false)]
pub struct SceneArg {
    /// The scene description (`scene.toml`); `bake` also takes a bare mesh
    /// (`.obj`, `.gltf`, `.glb`).
    #[arg(value_name = "SCENE")]
    scene: Option<PathBuf>,
    /// Generate the scene in memory instead of loading one:
    /// `KIND:TRIANGLES[:SEED]`, e.g. `city:10M`.
    ///
    /// The only kind is `city`: a grid of buildings whose facades are
    /// tessellated per storey and bay, on a ground quad, lit by a sun, a sky
    /// quad and a street lamp, with exactly TRIANGLES triangles (`k` and `M`
    /// suffixes allowed). The same spec always gives the same scene; SEED
    /// (default 0) varies the buildings.
    #[arg(long, value_name = "KIND:TRIANGLES[:SEED]")]
    procedural: Option<ProceduralSpec>,
}

impl SceneArg {
    /// Load or generate the scene, which must have a camera and lights.
    pub fn load(&self) -> anyhow::Result<Scene> {
        match (&self.scene, &self.procedural) {
            (_, Some(spec)) => Ok(spec.generate()?),
            (Some(path), None) => Ok(Scene::load(path)?),
            (None, None) => bail!("no scene given"),
        }
    }

    /// Load or generate the scene as its file gives it: a `scene.toml`
    /// without a camera or lights, or a bare mesh, loads too.
    pub fn load_file(&self) -> anyhow::Result<SceneFile> {
        match (&self.scene, &self.procedural) {
            (_, Some(spec)) => {
                let scene = spec.generate()?;
                Ok(SceneFile {
                    path: PathBuf::from(spec.to_string()),
                    triangles: scene.triangles,
                    camera: Some(scene.camera),
                    lights: scene.lights,
                })
            }
            (Some(path), None) => Ok(SceneFile::load(path)?),
            (None, None) => bail!("no scene given"),
        }
    }

    /// Whether the scene is a bare mesh, which has no camera or lights.
    pub fn is_bare_mesh(&self) -> bool {
        self.path().is_some_and(MeshFormat::is_mesh)
    }

    /// The files the scene is read from: the `scene.toml` and, when it
    /// parses, its mesh; each checked to be a regular file (a FIFO would
    /// block the reader).
    pub fn files(&self) -> anyhow::Result<Vec<PathBuf>> {
        let Some(path) = (match (&self.scene, &self.procedural) {
            (Some(path), None) => Some(path),
            _ => None,
        }) else {
            return Ok(Vec::new());
        };
        check_input(path)?;
        let mut files = vec![path.clone()];
        if MeshFormat::is_mesh(path) {
            return Ok(files);
        }
        let description = std::fs::read_to_string(path)
            .ok()
            .and_then(|text| srdh_build::scene::SceneDescription::parse(&text, path).ok());
        if let Some(description) = description {
            let mesh = path.parent().unwrap_or(Path::new("")).join(&description.mesh);
            // A missing mesh is the loader's to report.
            if mesh.exists() {
                check_input(&mesh)?;
            }
            files.push(mesh);
        }
        Ok(files)
    }

    /// The scene file's path, unless the scene is generated.
    pub fn path(&self) -> Option<&Path> {
        match (&self.scene, &self.procedural) {
            (Some(path), None) => Some(path),
            _ => None,
        }
    }

    /// The scene file's path, or the procedural spec, for messages.
    pub fn describe(&self) -> String {
        match (&self.scene, &self.procedural) {
            (_, Some(spec)) => spec.to_string(),
            (Some(path), None) => path.display().to_string(),
            (None, None) => String::new(),
        }
    }

    /// A short name: the scene's directory for `…/NAME/scene.toml`, else the
    /// file stem; the spec for a generated scene.
    pub fn name(&self) -> String {
        match (&self.scene, &self.procedural) {
            (Some(path), None) => bench::scene_name(path),
            _ => self.describe(),
        }
    }
}

/// Check, before any long computation, that `path` can be an output: a
/// regular file (or none yet) in a directory that exists, replaced
/// atomically; a character device or FIFO, written into; a symbolic link to
/// either, whose target is written. A directory, block device or socket is
/// refused, as is an output that is the same file as any of `inputs`.
pub fn check_output(path: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    use srdh_build::atomic::{resolve_links, Output};
    if path.as_os_str().is_empty() {
        bail!("the output path is empty");
    }
    let target = resolve_links(path).with_context(|| format!("cannot write {}", path.display()))?;
    match Output::of(&target) {
        Output::Stream => return Ok(()),
        Output::Other if target.is_dir() => bail!("cannot write {}: it is a directory", path.display()),
        Output::Other => bail!(
            "cannot write {}: not a regular file, character device or FIFO",
            path.display()
        ),
        Output::File => {}
    }
    for input in inputs {
        if same_file(&target, input) {
            bail!(
                "the output {} is the input {}: refusing to overwrite an input",
                path.display(),
                input.display()
            );
        }
    }
    let dir = match target.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    match std::fs::metadata(dir) {
        Ok(meta) if meta.is_dir() => Ok(()),
        Ok(_) => bail!(
            "cannot write {}: {} is not a directory",
            path.display(),
            dir.display()
        ),
        Err(e) => bail!(
            "cannot write {}: directory {}: {e}",
            path.display(),
            dir.display()
        ),
    }
}

/// Whether `a` and `b` name one existing file: the same device and inode
/// (so a hard link or another spelling is caught), or on other systems the
/// same canonical path.
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        }
    }
}

/// Check, before reading, that `path` is a regular file: opening a FIFO
/// would block, and reading a directory fails unhelpfully.
pub fn check_input(path: &Path) -> anyhow::Result<()> {
    srdh_build::input::check_regular_file(path).with_context(|| format!("cannot read {}", path.display()))
}

/// Write `report` as pretty JSON to `path`, whole or not at all.
pub fn write_json(path: &Path, report: &impl serde::Serialize) -> anyhow::Result<()> {
    write_text(path, &serde_json::to_string_pretty(report)?)
}

/// Write `text` to `path`, whole or not at all.
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    srdh_build::atomic::write_atomic(path, |w| w.write_all(text.as_bytes()))
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Where `bench` and `stability` also write their report.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// Also write the report as JSON here (a file is replaced atomically,
    /// a symbolic link's target is, a character device or FIFO is written
    /// into; never an input).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

impl ReportArgs {
    /// Refuse the JSON file or `chart` where either cannot be written or is
    /// one of `inputs`, before any work.
    pub fn check(&self, chart: Option<&Path>, inputs: &[PathBuf]) -> anyhow::Result<()> {
        let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
        for path in self.json.as_deref().into_iter().chain(chart) {
            check_output(path, &inputs)?;
        }
        Ok(())
    }

    /// Write `report` as JSON where asked, then draw it to `chart` where
    /// given.
    pub fn write<T: serde::Serialize>(
        &self,
        report: &T,
        chart: Option<&Path>,
        draw: impl FnOnce(&T, &Path) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        if let Some(path) = &self.json {
            write_json(path, report)?;
        }
        if let Some(path) = chart {
            draw(report, path)?;
        }
        Ok(())
    }
}

/// What `bench` and `stability` evaluate with: the test rays (rendered, or
/// read from a file), the kernel re-choice and the build parameters.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// Resolution N of the N×N test render [default: 256; with `stability
    /// --moves` or `--predict`, 64, one render per setup].
    #[arg(long, value_parser = resolution())]
    pub test_res: Option<u32>,
    /// Test on this ray file instead of rendering the test rays.
    #[arg(long)]
    pub test_rays: Option<PathBuf>,
    /// Rounds of bottom-up kernel re-choice after each build.
    #[arg(long, default_value_t = BenchConfig::default().kernel_passes)]
    pub kernel_passes: usize,
    #[command(flatten)]
    pub build: bake_config::BuildArgs,
}

impl EvalArgs {
    /// The benchmark configuration for a scene of `lights` lights: its test
    /// rays read, or the render's size checked; the rest as
    /// [`BenchConfig::default`].
    pub fn config(&self, lights: usize) -> anyhow::Result<BenchConfig> {
        let test_res = self.test_res.unwrap_or(BenchConfig::default().test_res);
        let test_rays = match &self.test_rays {
            Some(path) => {
                check_input(path)?;
                Some(srdh_build::rayfile::read_rays(path)?)
            }
            None => {
                check_render("--test-res", test_res, lights)?;
                None
            }
        };
        Ok(BenchConfig {
            test_res,
            test_rays,
            srdh: self.build.apply(SrdhConfig::DEFAULT)?,
            kernel_passes: self.kernel_passes,
            ..BenchConfig::default()
        })
    }
}

/// Map a regular file read-only: a ray file (blobs are mapped and validated
/// by `srdh_core::MappedBvh`).
pub fn map_file(path: &Path) -> anyhow::Result<Mmap> {
    check_input(path)?;
    let file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    // SAFETY: the map is read-only and private to this process; the file must
    // not be truncated while mapped (it is validated right after mapping, and a
    // concurrent writer is outside what any mmap-based reader can defend
    // against). `srdh` itself replaces files only by atomic rename, which
    // leaves existing maps intact.
    unsafe { Mmap::map(&file) }.with_context(|| format!("cannot map {}", path.display()))
}

/// A byte count in human units.
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["B", "KiB", "MiB", "GiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}
