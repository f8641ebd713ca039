//! `glossa mesh`: the default tongue, mesh information and conversion.

use anyhow::Context;
use glossa::mesh::tongue::{self, Resolution};
use std::path::PathBuf;

#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Write the default tongue (full and coarse .vtu) and its obstacles (.obj).
    Tongue {
        /// Output folder.
        #[arg(long, default_value = "meshes")]
        out: PathBuf,
    },
    /// Counts, volume, bounding box, per-muscle element counts, worst element quality.
    Info {
        /// A mesh (.vtu, .inp, an ArtiSynth folder) or coarse | full | artisynth.
        path: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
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
        Command::Info { path, json } => {
            let mesh = load(&path)?;
            let info = mesh.info();
            if json {
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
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
                println!(
                    "quality   worst scaled Jacobian {:.3} (element {})",
                    info.worst_quality, info.worst_element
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
