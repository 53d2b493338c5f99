//! Every shader under `shaders/` parses and validates with naga (each kernel after
//! `common.wgsl`, as the host compiles it), and every host struct that mirrors a shader
//! struct has the shader's size and field offsets. No adapter needed: this
//! catches shader breakage in plain `cargo test`.

use std::path::Path;

use irs_uav::backend::gpu::layout::{MAX_JAMMERS, SLOT_FRESH, TWINS};
use irs_uav::backend::gpu::{
    CHANNEL_GAIN_WGSL, COMMON_WGSL, PHASE_MM_WGSL, RESIDENT_TIERS, phase_mm_for_jammers,
};
use wgpu::naga;
use wgpu::naga::valid::{Capabilities, ValidationFlags, Validator};

fn shader_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders")
}

/// The source the host compiles for `file`: `common.wgsl` alone, or a kernel after it.
fn compiled_source(file: &str) -> String {
    let text = std::fs::read_to_string(shader_dir().join(file)).expect("readable shader");
    if file == "common.wgsl" {
        text
    } else {
        COMMON_WGSL.to_string() + &text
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

#[test]
fn every_shader_parses_and_validates() {
    let mut seen = 0;
    for entry in std::fs::read_dir(shader_dir()).expect("shaders/ exists") {
        let path = entry.expect("readable entry").path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            let file = path.file_name().unwrap().to_string_lossy().into_owned();
            parse(&path.display().to_string(), &compiled_source(&file));
            seen += 1;
        }
    }
    assert!(
        seen >= 3,
        "expected common.wgsl and the two kernels under shaders/, found {seen}"
    );
}

#[test]
fn the_crate_embeds_the_files_under_shaders() {
    for (file, embedded) in [
        ("channel_gain.wgsl", CHANNEL_GAIN_WGSL),
        ("phase_mm.wgsl", PHASE_MM_WGSL),
    ] {
        assert_eq!(compiled_source(file), embedded, "{file}");
    }
}

#[test]
fn entry_points_are_the_ones_the_host_dispatches() {
    for (file, source, expected) in [
        (
            "channel_gain.wgsl",
            CHANNEL_GAIN_WGSL,
            &["cascade_sums", "finish_gains"][..],
        ),
        (
            "phase_mm.wgsl",
            PHASE_MM_WGSL,
            &[
                "start",
                "iterate",
                "finish",
                "iterate_resident",
                "iterate_family",
                "iterate_family_resident",
            ][..],
        ),
    ] {
        let (module, _) = parse(file, source);
        let names: Vec<&str> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        for name in expected {
            assert!(
                names.contains(name),
                "{file} lacks entry point {name}: {names:?}"
            );
        }
    }
}

#[test]
fn host_structs_match_their_shader_twins() {
    assert!(!TWINS.is_empty());
    for twin in TWINS {
        let (module, _) = parse(twin.shader, &compiled_source(twin.shader));
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(twin.name))
            .unwrap_or_else(|| panic!("{} has no struct {}", twin.shader, twin.name));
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
    for (file, source) in [
        ("channel_gain.wgsl", CHANNEL_GAIN_WGSL),
        ("phase_mm.wgsl", PHASE_MM_WGSL),
    ] {
        let (module, _) = parse(file, source);
        for (_, ty) in module.types.iter() {
            if let (naga::TypeInner::Struct { .. }, Some(name)) = (&ty.inner, &ty.name) {
                // Function values, never in a buffer: nothing on the host to match.
                if ["Exact", "Compensated", "ElementFrame"].contains(&name.as_str()) {
                    continue;
                }
                assert!(
                    TWINS
                        .iter()
                        .any(|t| (t.shader == file || t.shader == "common.wgsl") && t.name == name),
                    "{file}::{name} has no host twin in backend::gpu::layout::TWINS"
                );
            }
        }
    }
}

/// The value of a module-scope `const` that is a plain u32 literal.
fn u32_constant(module: &naga::Module, name: &str) -> u32 {
    let (_, constant) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no const {name}"));
    match module.global_expressions[constant.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => v,
        ref other => panic!("const {name} is not a u32 literal: {other:?}"),
    }
}

/// The host compiles `iterate_resident` once per tier from a rewritten copy of the shader:
/// every copy validates, has the tier's sizes, and keeps the host's slot-state encoding.
#[test]
fn every_resident_tier_validates_with_its_sizes() {
    let (module, _) = parse("phase_mm.wgsl", PHASE_MM_WGSL);
    assert_eq!(u32_constant(&module, "FRESH"), SLOT_FRESH);
    for tier in RESIDENT_TIERS {
        let source = tier.source();
        let (module, _) = parse(&format!("phase_mm.wgsl for {tier:?}"), &source);
        assert_eq!(u32_constant(&module, "WORKGROUP_SIZE"), tier.workgroup_size);
        assert_eq!(u32_constant(&module, "RESIDENT"), tier.resident);
        let entry = module
            .entry_points
            .iter()
            .find(|e| e.name == "iterate_resident")
            .expect("iterate_resident");
        assert_eq!(
            entry.workgroup_size,
            [tier.workgroup_size, 1, 1],
            "{tier:?}"
        );
    }
    assert!(
        RESIDENT_TIERS
            .windows(2)
            .all(|w| w[0].capacity() < w[1].capacity()),
        "tiers grow, so the first that holds an array is the smallest"
    );
}

/// The host compiles the phase kernels once per number of jammers J from a rewritten copy:
/// every J from 1 to the host's `MAX_JAMMERS` validates with its `JAMMERS`, alone, in every
/// resident tier and in the family search's workgroup on CPU adapters, and the shader's
/// struct lanes (`MAX_JAMMERS`) are the host's.
#[test]
fn every_jammer_count_validates() {
    let (module, _) = parse("phase_mm.wgsl", PHASE_MM_WGSL);
    assert_eq!(u32_constant(&module, "MAX_JAMMERS") as usize, MAX_JAMMERS);
    assert_eq!(
        u32_constant(&module, "JAMMERS"),
        1,
        "as written: one jammer"
    );
    for jammers in 1..=MAX_JAMMERS {
        let source = phase_mm_for_jammers(PHASE_MM_WGSL, jammers);
        let (module, _) = parse(&format!("phase_mm.wgsl for J = {jammers}"), &source);
        assert_eq!(u32_constant(&module, "JAMMERS") as usize, jammers);
        for tier in RESIDENT_TIERS {
            let source = phase_mm_for_jammers(&tier.source(), jammers);
            parse(
                &format!("phase_mm.wgsl for J = {jammers}, {tier:?}"),
                &source,
            );
        }
    }
}
