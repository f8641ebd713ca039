//! `glossa params`: every parameter of the registry, with its unit, valid
//! range, default and source (the table of `docs/parameters.md`).

#[derive(clap::Args, Debug)]
pub struct Args {}

/// The markdown table of every parameter a scenario or sweep file reads.
pub fn markdown() -> String {
    let mut out = String::from(
        "# Parameters\n\n\
         Every numeric key of a scenario file (and of a sweep file, which is a scenario\n\
         with `[patterns]` and `[sweep]`, and of a tracking file, a scenario with\n\
         `[recording]`, `[registration]`, `[tracking]`, `[effects]`, `[jaw]` and\n\
         `[hyoid]`), as the registry declares it: the key as\n\
         written (with the short name the calibration accepts), its unit, its valid\n\
         range, its default and the source of the default. A value outside its range\n\
         is refused with the file, the line and the key. This page is written by\n\
         `glossa params` (a test checks that it is current).\n\n\
         | key | unit | range | default | what it is | source |\n\
         |---|---|---|---|---|---|\n",
    );
    let mut sections = glossa::scenario::parameter_sets();
    sections.extend(glossa::sweep::parameter_sets());
    sections.extend(glossa::track::file::parameter_sets());
    for (section, sets) in &sections {
        let refs: Vec<&dyn glossa::params::ParamSet> = sets.iter().map(|b| b.as_ref()).collect();
        glossa::params::markdown_table(section, &refs, &mut out);
    }
    out
}

pub fn run(_: Args) -> anyhow::Result<()> {
    print!("{}", markdown());
    Ok(())
}
