//! The bindings of an assembled pass, read from its WGSL by naga
//! (reflection): the GPU backend builds each pass's bind group layouts
//! from them and binds its buffers by the variables' names, so that no
//! binding number is kept by hand on the Rust side.

use super::GpuError;

/// How a binding is accessed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BindingKind {
    Uniform,
    Storage { read_only: bool },
}

/// One `@group(g) @binding(b) var<...> name` of a module.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Binding {
    pub group: u32,
    pub binding: u32,
    pub name: String,
    pub kind: BindingKind,
    /// Whether the module's entry point (the pass) reads it, and writes
    /// it (naga's analysis of the pass's function and what it calls).
    pub read: bool,
    pub written: bool,
}

/// The bindings of a WGSL module, by group then binding number.
pub fn bindings(label: &str, source: &str) -> Result<Vec<Binding>, GpuError> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| GpuError::Wgpu(format!("{label}: {}", e.emit_to_string(source))))?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| GpuError::Wgpu(format!("{label}: {}", e.emit_to_string(source))))?;
    let entry = (!module.entry_points.is_empty()).then(|| info.get_entry_point(0));
    let mut out = Vec::new();
    for (handle, var) in module.global_variables.iter() {
        let Some(b) = &var.binding else { continue };
        let kind = match var.space {
            naga::AddressSpace::Uniform => BindingKind::Uniform,
            naga::AddressSpace::Storage { access } => BindingKind::Storage {
                read_only: !access.contains(naga::StorageAccess::STORE),
            },
            other => {
                return Err(GpuError::Wgpu(format!(
                    "{label}: binding {} is in the unsupported address space {other:?}",
                    var.name.as_deref().unwrap_or("?")
                )))
            }
        };
        let uses = entry.map_or(naga::valid::GlobalUse::all(), |f| f[handle]);
        out.push(Binding {
            group: b.group,
            binding: b.binding,
            name: var.name.clone().unwrap_or_default(),
            kind,
            read: uses.intersects(naga::valid::GlobalUse::READ | naga::valid::GlobalUse::ATOMIC),
            written: uses
                .intersects(naga::valid::GlobalUse::WRITE | naga::valid::GlobalUse::ATOMIC),
        });
    }
    out.sort_by_key(|b| (b.group, b.binding));
    Ok(out)
}

/// The number of bind groups the bindings use (one more than the largest group).
pub fn group_count(bindings: &[Binding]) -> u32 {
    bindings.iter().map(|b| b.group + 1).max().unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::gpu::shaders::Pass;

    fn uses(pass: Pass) -> Vec<Binding> {
        bindings(pass.name(), &pass.source()).unwrap()
    }

    fn find<'a>(b: &'a [Binding], name: &str) -> &'a Binding {
        b.iter().find(|b| b.name == name).unwrap()
    }

    /// The passes' reads and writes as their doc comments state them: the
    /// element pass reads the state and writes only its own force slots
    /// (no scatter), the node pass gathers those and advances the state,
    /// the stable-step pass writes only its reduction.
    #[test]
    fn each_pass_reads_and_writes_what_it_says() {
        let e = uses(Pass::ElementForces);
        for name in ["u", "v", "elements", "fibres"] {
            let b = find(&e, name);
            assert!(b.read && !b.written, "element_forces {name}: {b:?}");
        }
        let f = find(&e, "forces");
        assert!(f.written && !f.read, "{f:?}");
        assert!(
            !find(&e, "nodes").read,
            "element_forces reads no node table"
        );

        let n = uses(Pass::NodeUpdate);
        for name in ["u", "u_err", "v"] {
            let b = find(&n, name);
            assert!(b.read && b.written, "node_update {name}: {b:?}");
        }
        let f = find(&n, "forces");
        assert!(f.read && !f.written, "{f:?}");
        assert!(!find(&n, "elements").read && !find(&n, "elements").written);

        let s = uses(Pass::StableTimeStep);
        let written: Vec<&str> = s
            .iter()
            .filter(|b| b.written)
            .map(|b| b.name.as_str())
            .collect();
        assert_eq!(written, ["dt_min"]);
    }
}
