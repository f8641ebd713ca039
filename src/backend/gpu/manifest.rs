//! The list of the compute passes and the shader files each is assembled
//! from (`shaders/passes.txt`), read by build.rs (which validates every
//! assembly with naga) and by the GPU backend (which compiles the same
//! assembly). This file stands alone (no `crate::` paths) so that build.rs
//! can include it.

/// One pass: its name (= the WGSL entry point and the CPU twin's module)
/// and its files, in order, as paths under `shaders/` without `.wgsl`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PassFiles {
    pub pass: String,
    pub files: Vec<String>,
}

/// Parses the manifest: `pass: file file ...` lines, `#` comments and
/// blank lines ignored. Every pass must end with its own file
/// `passes/<pass>`, and name each file once.
pub fn parse(text: &str) -> Result<Vec<PassFiles>, String> {
    let mut out: Vec<PassFiles> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let at = |m: String| format!("shaders/passes.txt:{}: {m}", i + 1);
        let (pass, files) = line
            .split_once(':')
            .ok_or_else(|| at("expected `pass: files`".into()))?;
        let pass = pass.trim().to_string();
        let files: Vec<String> = files.split_whitespace().map(str::to_string).collect();
        if out.iter().any(|p| p.pass == pass) {
            return Err(at(format!("pass {pass} is listed twice")));
        }
        if files.last().map(String::as_str) != Some(&format!("passes/{pass}")) {
            return Err(at(format!(
                "pass {pass} must end with its own file passes/{pass}"
            )));
        }
        for (k, f) in files.iter().enumerate() {
            if files[..k].contains(f) {
                return Err(at(format!("pass {pass} names {f} twice")));
            }
        }
        out.push(PassFiles { pass, files });
    }
    Ok(out)
}

/// The source of an assembled pass: each file in order, after a comment
/// line that names it, and the line where each file's text starts (1-based),
/// to map a line of the assembly back to its file.
pub fn assemble(
    files: &[String],
    source_of: impl Fn(&str) -> Option<String>,
) -> Result<(String, Vec<(String, usize)>), String> {
    let mut text = String::new();
    let mut starts = Vec::new();
    for f in files {
        let body = source_of(f).ok_or_else(|| format!("shaders/{f}.wgsl is missing"))?;
        text.push_str(&format!("// ---- shaders/{f}.wgsl\n"));
        starts.push((f.clone(), text.lines().count() + 1));
        text.push_str(&body);
        if !body.ends_with('\n') {
            text.push('\n');
        }
    }
    Ok((text, starts))
}

/// The file and line (1-based) of line `line` of an assembly with file
/// starts `starts` ([`assemble`]).
pub fn locate(starts: &[(String, usize)], line: usize) -> Option<(String, usize)> {
    starts
        .iter()
        .rev()
        .find(|(_, start)| *start <= line)
        .map(|(f, start)| (format!("shaders/{f}.wgsl"), line - start + 1))
}
