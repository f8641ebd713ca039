//! `glossa gpu`: the wgpu adapter that `--backend gpu` takes, its driver,
//! and a compilation of every compute pass on it (a check of the driver
//! before a long run).

use anyhow::Context;
use glossa::backend::gpu::{context::driver_warning, GpuContext, GpuOptions};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Accept a software adapter (lavapipe) as GLOSSA_ALLOW_SOFTWARE_GPU=1 does.
    #[arg(long)]
    pub allow_software: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut options = GpuOptions::default();
    options.allow_software |= args.allow_software;
    let ctx = GpuContext::new(&options).context("glossa gpu: no adapter taken")?;
    println!("adapter: {}", ctx.describe());
    println!("driver: {} {}", ctx.info.driver, ctx.info.driver_info);
    let compile = ctx
        .compile_passes()
        .context("glossa gpu: compiling the compute passes failed")?;
    println!("compute passes compiled in {:.2} s", compile.as_secs_f64());
    if let Some(w) = driver_warning(&ctx.info) {
        anyhow::bail!("glossa gpu: {w}");
    }
    Ok(())
}
