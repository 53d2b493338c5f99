//! Every shader module the host can build ([`ShaderVariant::all`]: each family after its
//! prelude and `common.wgsl`, for every jammer count and resident tier) parses and validates
//! with naga, declares the constants of its variant, and every host struct that mirrors a
//! shader struct has the shader's size and field offsets. No adapter needed: this catches
//! shader breakage in plain `cargo test`.

use std::path::{Path, PathBuf};

use crate::backend::gpu::layout::{MAX_JAMMERS, SLOT_FRESH, TWINS};
use crate::backend::gpu::{COMMON, RESIDENT_TIERS, ShaderFamily, ShaderVariant};
use wgpu::naga;
use wgpu::naga::valid::{Capabilities, ValidationFlags, Validator};

fn shader_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders")
}

/// Every `.wgsl` file under `crates/kernels/shaders/`, as paths relative to it.
fn files_on_disk(dir: &Path, out: &mut Vec<String>) {
    for entry in std::fs::read_dir(dir).expect("readable shaders/ folder") {
        let path = entry.expect("readable entry").path();
        if path.is_dir() {
            files_on_disk(&path, out);
        } else if path.extension().is_some_and(|e| e == "wgsl") {
            let relative = path.strip_prefix(shader_dir()).expect("under shaders/");
            out.push(relative.to_string_lossy().replace('\\', "/"));
        }
    }
}

fn parse(name: &str, source: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    (module, info)
}

/// The module of the first variant (J = 1, streaming before resident) whose source holds
/// `file`.
fn module_with(file: &str) -> (ShaderVariant, naga::Module) {
    let variant = ShaderVariant::all()
        .into_iter()
        .find(|v| file == COMMON.path || v.family().files().iter().any(|f| f.path == file))
        .unwrap_or_else(|| panic!("no variant compiles {file}"));
    (variant, parse(file, &variant.source()).0)
}

/// The value of a module-scope `const` that is a plain u32 literal, if declared.
fn u32_constant(module: &naga::Module, name: &str) -> Option<u32> {
    let (_, constant) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))?;
    match module.global_expressions[constant.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => Some(v),
        ref other => panic!("const {name} is not a u32 literal: {other:?}"),
    }
}

#[test]
fn the_crate_embeds_every_file_under_shaders() {
    let mut on_disk = Vec::new();
    files_on_disk(&shader_dir(), &mut on_disk);
    let embedded: Vec<_> = std::iter::once(COMMON)
        .chain(
            ShaderFamily::ALL
                .iter()
                .flat_map(|f| f.files().iter().copied()),
        )
        .collect();
    for file in &on_disk {
        let found = embedded
            .iter()
            .find(|f| f.path == file)
            .unwrap_or_else(|| panic!("shaders/{file} is in no family"));
        let text = std::fs::read_to_string(shader_dir().join(file)).expect("readable shader");
        assert_eq!(found.text, text, "shaders/{file}");
    }
    for file in &embedded {
        assert!(
            on_disk.contains(&file.path.to_string()),
            "{} not on disk",
            file.path
        );
    }
    assert!(on_disk.len() >= 8, "found {on_disk:?}");
}

/// Every variant validates, declares its own constants and has the entry points the host
/// dispatches, with the variant's workgroup size.
#[test]
fn every_variant_validates_with_its_constants() {
    let variants = ShaderVariant::all();
    // The channel gains, and two phase families plus two per tier for each J.
    assert_eq!(
        variants.len(),
        1 + MAX_JAMMERS * 2 * (1 + RESIDENT_TIERS.len())
    );
    for variant in variants {
        let name = format!("{variant:?}");
        let (module, _) = parse(&name, &variant.source());
        assert_eq!(
            u32_constant(&module, "WORKGROUP_SIZE"),
            Some(variant.workgroup_size()),
            "{name}"
        );
        let jammers = u32_constant(&module, "JAMMERS").map(|j| j as usize);
        match variant.family() {
            ShaderFamily::ChannelGain => assert_eq!(jammers, None, "{name}"),
            _ => {
                assert_eq!(jammers, Some(variant.jammers()), "{name}");
                assert!((1..=MAX_JAMMERS).contains(&variant.jammers()), "{name}");
                assert_eq!(
                    u32_constant(&module, "MAX_JAMMERS").map(|j| j as usize),
                    Some(MAX_JAMMERS),
                    "{name}"
                );
                assert_eq!(u32_constant(&module, "FRESH"), Some(SLOT_FRESH), "{name}");
            }
        }
        assert_eq!(
            u32_constant(&module, "RESIDENT"),
            variant.tier().map(|t| t.resident),
            "{name}"
        );
        assert_eq!(variant.tier().is_some(), variant.family().resident());
        for &entry in variant.family().entry_points() {
            let point = module
                .entry_points
                .iter()
                .find(|e| e.name == entry)
                .unwrap_or_else(|| panic!("{name} lacks entry point {entry}"));
            if !entry.starts_with("finish_") {
                assert_eq!(
                    point.workgroup_size,
                    [variant.workgroup_size(), 1, 1],
                    "{name}: {entry}"
                );
            }
        }
    }
}

/// Only the family search's modules declare its binding and workgroup memory.
#[test]
fn each_module_holds_only_its_globals() {
    for variant in ShaderVariant::all() {
        let (module, _) = parse(&format!("{variant:?}"), &variant.source());
        let has = |name: &str| {
            module
                .global_variables
                .iter()
                .any(|(_, g)| g.name.as_deref() == Some(name))
        };
        let family_search = matches!(
            variant.family(),
            ShaderFamily::Family | ShaderFamily::FamilyResident
        );
        assert_eq!(has("families"), family_search, "{variant:?}");
        assert_eq!(has("shared_family"), family_search, "{variant:?}");
        assert_eq!(
            has("tasks"),
            variant.family() != ShaderFamily::ChannelGain,
            "{variant:?}"
        );
        assert!(has("partial"), "{variant:?}");
    }
}

#[test]
fn resident_tiers_grow() {
    assert!(
        RESIDENT_TIERS
            .windows(2)
            .all(|w| w[0].capacity() < w[1].capacity()),
        "tiers grow, so the first that holds an array is the smallest"
    );
}

#[test]
fn host_structs_match_their_shader_twins() {
    assert!(!TWINS.is_empty());
    for twin in TWINS {
        let (variant, module) = module_with(twin.shader);
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(twin.name))
            .unwrap_or_else(|| panic!("{variant:?} has no struct {}", twin.name));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{}::{} is not a struct", twin.shader, twin.name);
        };
        assert_eq!(
            *span as usize, twin.size,
            "{}::{}: shader size {span}, host size {}",
            twin.shader, twin.name, twin.size
        );
        let shader_fields: Vec<(&str, usize)> = members
            .iter()
            .map(|m| (m.name.as_deref().unwrap_or("?"), m.offset as usize))
            .collect();
        assert_eq!(
            shader_fields, twin.fields,
            "{}::{}: field names and offsets",
            twin.shader, twin.name
        );
    }
}

#[test]
fn every_shader_struct_has_a_host_twin() {
    for family in ShaderFamily::ALL {
        let variant = ShaderVariant::all()
            .into_iter()
            .find(|v| v.family() == family)
            .expect("every family has a variant");
        let (module, _) = parse(&format!("{variant:?}"), &variant.source());
        for (_, ty) in module.types.iter() {
            if let (naga::TypeInner::Struct { .. }, Some(name)) = (&ty.inner, &ty.name) {
                // Function values, never in a buffer: nothing on the host to match.
                if ["Exact", "Compensated", "ElementFrame"].contains(&name.as_str()) {
                    continue;
                }
                let declared_in = |path: &str| {
                    std::iter::once(&COMMON)
                        .chain(family.files())
                        .any(|f| f.path == path)
                };
                assert!(
                    TWINS
                        .iter()
                        .any(|t| t.name == name && declared_in(t.shader)),
                    "{family:?}::{name} has no host twin in backend::gpu::layout::TWINS"
                );
            }
        }
    }
}
