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
}

/// The bindings of a WGSL module, by group then binding number.
pub fn bindings(label: &str, source: &str) -> Result<Vec<Binding>, GpuError> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| GpuError::Wgpu(format!("{label}: {}", e.emit_to_string(source))))?;
    let mut out = Vec::new();
    for (_, var) in module.global_variables.iter() {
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
        out.push(Binding {
            group: b.group,
            binding: b.binding,
            name: var.name.clone().unwrap_or_default(),
            kind,
        });
    }
    out.sort_by_key(|b| (b.group, b.binding));
    Ok(out)
}

/// The number of bind groups the bindings use (one more than the largest group).
pub fn group_count(bindings: &[Binding]) -> u32 {
    bindings.iter().map(|b| b.group + 1).max().unwrap_or(0)
}
