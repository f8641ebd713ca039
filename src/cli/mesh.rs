//! `glossa mesh`: the default tongue, mesh information and conversion.

use anyhow::Context;
use glossa::mesh::tongue::{self, Resolution};
use glossa::mesh::{Mesh, Spread};
use glossa::model::critical_step::{element_step_terms, StepTerms};
use glossa::model::{Model, ModelConfig};
use std::path::PathBuf;

#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Write the default tongue (full and coarse .vtu) and its obstacles (.obj).
    Tongue {
        /// Output folder.
        #[arg(long, default_value = "meshes")]
        out: PathBuf,
    },
    /// Counts, volume, bounding box, per-muscle element counts, element
    /// sizes and shapes, and the elements' critical steps with what limits
    /// the smallest.
    Info {
        /// A mesh (.vtu, .inp, an ArtiSynth folder) or coarse | full | artisynth.
        path: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Every muscle's activation for the critical steps (their fibres'
        /// stiffness, the series elastic element's included).
        #[arg(long, default_value_t = 0.0)]
        activation: f64,
    },
    /// Convert between .vtu and .inp.
    Convert { input: String, output: PathBuf },
}

fn load(path: &str) -> anyhow::Result<glossa::mesh::Mesh> {
    Ok(match path {
        "coarse" => tongue::try_generate(Resolution::Coarse)?.mesh,
        "full" => tongue::try_generate(Resolution::Full)?.mesh,
        "artisynth" => glossa::mesh::read_mesh(&glossa::scenario::artisynth_dir())?,
        p => glossa::mesh::read_mesh(std::path::Path::new(p))?,
    })
}

pub fn run(c: Command) -> anyhow::Result<()> {
    match c {
        Command::Tongue { out } => {
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            tongue::write_default_set(&out)?;
            println!("wrote the default tongue (tongue_full.vtu, tongue_coarse.vtu) and its obstacles to {}", out.display());
        }
        Command::Info {
            path,
            json,
            activation,
        } => {
            anyhow::ensure!(
                (0.0..=1.0).contains(&activation),
                "--activation {activation}: an activation is between 0 and 1"
            );
            let mesh = load(&path)?;
            let info = mesh.info();
            let steps = critical_steps(&mesh, activation)?;
            if json {
                let mut v = serde_json::to_value(&info)?;
                v["critical_step"] = serde_json::to_value(&steps)?;
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                print_info(&mesh, &info, &steps);
            }
        }
        Command::Convert { input, output } => {
            // A folder in the way is refused before anything is written
            // (the write would leave its temporary file beside it).
            anyhow::ensure!(
                !output.is_dir(),
                "{}: is a folder: the output must be a .vtu or .inp file",
                output.display()
            );
            let mesh = load(&input)?;
            match output.extension().and_then(|e| e.to_str()) {
                Some("vtu") => glossa::mesh::vtu::write_mesh(&mesh, &output)?,
                Some("inp") => {
                    let text = glossa::mesh::abaqus::write_inp(&mesh);
                    let tmp = output.with_extension("inp.tmp");
                    let written = std::fs::write(&tmp, text)
                        .with_context(|| format!("writing {}", tmp.display()))
                        .and_then(|()| {
                            std::fs::rename(&tmp, &output)
                                .with_context(|| format!("writing {}", output.display()))
                        });
                    if written.is_err() {
                        let _ = std::fs::remove_file(&tmp);
                    }
                    written?;
                }
                _ => anyhow::bail!("{}: the output must end in .vtu or .inp", output.display()),
            }
            println!("wrote {}", output.display());
        }
    }
    Ok(())
}

/// The spread of the elements' critical steps and what limits the smallest
/// (`glossa mesh info`).
#[derive(serde::Serialize)]
struct CriticalSteps {
    /// The activation of every muscle, and the conditions.
    activation: f64,
    conditions: &'static str,
    /// Each element's critical step, s.
    step_s: Spread,
    /// Each element's size for the step (the edge of a cube of the same
    /// step), m.
    size_m: Spread,
    /// Each element's wave modulus rho c^2, Pa.
    modulus_pa: Spread,
    worst: WorstElement,
}

#[derive(serde::Serialize)]
struct WorstElement {
    element: u64,
    centroid_m: [f64; 3],
    step_s: f64,
    size_m: f64,
    modulus_pa: f64,
    /// The wave modulus's parts, Pa.
    bulk_pa: f64,
    shear_pa: f64,
    hourglass_pa: f64,
    fibre_pa: f64,
    /// Its step over the median, and the two factors of that ratio: its
    /// size over the median size, and sqrt(median modulus / its modulus).
    step_of_median: f64,
    size_factor: f64,
    modulus_factor: f64,
    /// "size", or the part of the wave modulus above the median's most:
    /// "bulk modulus", "shear modulus", "hourglass control" or "fibre
    /// stiffness".
    limited_by: &'static str,
}

const CONDITIONS: &str = "default tissue and solver parameters, at rest; \
    dt_e = 2 / sqrt(8 c^2 sum_a |B_a|^2), rho c^2 = bulk + shear + hourglass + fibre \
    (the run steps at 0.9 of the smallest)";

fn critical_steps(mesh: &Mesh, activation: f64) -> anyhow::Result<CriticalSteps> {
    let model = Model::new(mesh, &ModelConfig::default())?;
    let rest = vec![[0.0; 3]; model.n_nodes];
    let levels = vec![activation; model.channels.len()];
    let terms: Vec<StepTerms> = (0..model.n_elements)
        .map(|e| {
            element_step_terms(&model, e, &rest, &levels)
                .ok_or_else(|| anyhow::anyhow!("element {} is inverted", mesh.element_ids[e]))
        })
        .collect::<anyhow::Result<_>>()?;
    let steps: Vec<f64> = terms.iter().map(StepTerms::critical_step_s).collect();
    let sizes: Vec<f64> = terms.iter().map(StepTerms::size_m).collect();
    let moduli: Vec<f64> = terms.iter().map(|t| t.modulus_pa).collect();
    let (step_s, size_m, modulus_pa) =
        (Spread::of(&steps), Spread::of(&sizes), Spread::of(&moduli));
    let e = (0..steps.len())
        .min_by(|&a, &b| steps[a].total_cmp(&steps[b]))
        .ok_or_else(|| anyhow::anyhow!("the mesh has no elements"))?;
    let t = terms[e];
    let size_factor = sizes[e] / size_m.median;
    let modulus_factor = (modulus_pa.median / t.modulus_pa).sqrt();
    let median_part = |f: fn(&StepTerms) -> f64| {
        let v: Vec<f64> = terms.iter().map(f).collect();
        Spread::of(&v).median
    };
    let excess = [
        ("bulk modulus", t.bulk_pa - median_part(|t| t.bulk_pa)),
        ("shear modulus", t.shear_pa - median_part(|t| t.shear_pa)),
        (
            "hourglass control",
            t.hourglass_pa - median_part(|t| t.hourglass_pa),
        ),
        ("fibre stiffness", t.fibre_pa - median_part(|t| t.fibre_pa)),
    ];
    let stiffest = excess
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or("bulk modulus", |p| p.0);
    Ok(CriticalSteps {
        activation,
        conditions: CONDITIONS,
        step_s,
        size_m,
        modulus_pa,
        worst: WorstElement {
            element: mesh.element_ids[e],
            centroid_m: mesh.element_centroid(e),
            step_s: steps[e],
            size_m: sizes[e],
            modulus_pa: t.modulus_pa,
            bulk_pa: t.bulk_pa,
            shear_pa: t.shear_pa,
            hourglass_pa: t.hourglass_pa,
            fibre_pa: t.fibre_pa,
            step_of_median: steps[e] / step_s.median,
            size_factor,
            modulus_factor,
            limited_by: if size_factor <= modulus_factor {
                "size"
            } else {
                stiffest
            },
        },
    })
}

fn print_info(mesh: &Mesh, info: &glossa::mesh::MeshInfo, steps: &CriticalSteps) {
    println!("mesh      {}", mesh.source);
    println!("nodes     {}", info.nodes);
    println!("elements  {}", info.elements);
    println!("volume    {:.2} cm^3", info.volume_m3 * 1e6);
    println!(
        "box       x [{:.2}, {:.2}]  y [{:.2}, {:.2}]  z [{:.2}, {:.2}] cm",
        100.0 * info.bbox_min_m[0],
        100.0 * info.bbox_max_m[0],
        100.0 * info.bbox_min_m[1],
        100.0 * info.bbox_max_m[1],
        100.0 * info.bbox_min_m[2],
        100.0 * info.bbox_max_m[2]
    );
    let q = &info.quality;
    let spread = |s: &Spread, scale: f64, digits: usize| {
        format!(
            "min {:.d$}  1% {:.d$}  5% {:.d$}  median {:.d$}  95% {:.d$}  99% {:.d$}  max {:.d$}",
            scale * s.min,
            scale * s.p1,
            scale * s.p5,
            scale * s.median,
            scale * s.p95,
            scale * s.p99,
            scale * s.max,
            d = digits
        )
    };
    println!(
        "quality   worst scaled Jacobian {:.3} (element {})",
        info.worst_quality, info.worst_element
    );
    println!(
        "  shortest edge (mm)  {}",
        spread(&q.shortest_edge_m, 1e3, 2)
    );
    println!("  edge ratio          {}", spread(&q.edge_ratio, 1.0, 2));
    println!(
        "  scaled Jacobian     {}",
        spread(&q.scaled_jacobian, 1.0, 3)
    );
    println!(
        "  uniform: {:.2}% of the elements have a shortest edge of at least {} of the median and an edge ratio of at most {}",
        100.0 * q.uniform_share,
        glossa::mesh::UNIFORM_SHORTEST_EDGE,
        glossa::mesh::UNIFORM_EDGE_RATIO
    );
    println!(
        "critical step, every muscle at activation {} ({})",
        steps.activation, steps.conditions
    );
    println!("  step (us)           {}", spread(&steps.step_s, 1e6, 2));
    println!("  size (mm)           {}", spread(&steps.size_m, 1e3, 2));
    println!(
        "  wave modulus (kPa)  {}",
        spread(&steps.modulus_pa, 1e-3, 1)
    );
    let w = &steps.worst;
    println!(
        "  smallest: element {} at ({:.2}, {:.2}, {:.2}) cm, {:.3e} s, {:.2} of the median: \
         limited by its {} (size {:.2} mm, {:.2} of the median; sqrt(median modulus / its modulus) {:.2})",
        w.element,
        100.0 * w.centroid_m[0],
        100.0 * w.centroid_m[1],
        100.0 * w.centroid_m[2],
        w.step_s,
        w.step_of_median,
        w.limited_by,
        1e3 * w.size_m,
        w.size_factor,
        w.modulus_factor
    );
    let part = |p: f64| 100.0 * p / w.modulus_pa;
    println!(
        "    its wave modulus {:.1} kPa: bulk {:.1}%, shear {:.2}%, hourglass {:.2}%, fibre {:.2}%",
        1e-3 * w.modulus_pa,
        part(w.bulk_pa),
        part(w.shear_pa),
        part(w.hourglass_pa),
        part(w.fibre_pa)
    );
    println!("muscles");
    for (name, n) in &info.muscles {
        println!("  {name:8} {n:6} elements");
    }
    println!("node sets");
    for (name, n) in &info.node_sets {
        println!("  {name:12} {n:6} nodes");
    }
}
