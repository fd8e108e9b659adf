//! The node API over the whole library: every op cites its source, choice params
//! list their enum's names, and a misnamed choice is a located error naming them.

use inkgraph_graph::doc::DocLimits;
use inkgraph_graph::params::{Choice, ParamKind, ParamValue};
use inkgraph_graph::{session, validate};

use crate::basic::PatternKind;

#[test]
fn every_op_cites_a_paper_or_says_utility() {
    let reg = crate::registry();
    for name in reg.names() {
        let s = reg.schema(name).unwrap();
        assert!(!s.spec.cites.trim().is_empty(), "{name} has no `cites`");
        assert!(!s.spec.doc.is_empty(), "{name} has no doc");
        for p in s.spec.inputs.iter().chain(&s.spec.outputs) {
            assert!(!p.doc.is_empty(), "{name}: port `{}` has no doc", p.name);
        }
    }
}

#[test]
fn choice_params_list_their_enum_and_default_to_one_of_them() {
    let reg = crate::registry();
    let kind = reg
        .schema("gen.pattern")
        .unwrap()
        .params
        .iter()
        .find(|p| p.name == "kind")
        .cloned();
    let kind = kind.unwrap();
    assert_eq!(kind.choices, PatternKind::NAMES);
    assert_eq!(kind.default, Some(ParamValue::Str("disks".into())));
    let mut n = 0;
    for name in reg.names() {
        for p in reg.schema(name).unwrap().params {
            if p.choices.is_empty() {
                continue;
            }
            n += 1;
            assert_eq!(p.kind, ParamKind::Str, "{name}.{}", p.name);
            match &p.default {
                Some(ParamValue::Str(d)) => {
                    assert!(p.choices.contains(&d.as_str()), "{name}.{}: {d}", p.name)
                }
                d => panic!("{name}.{}: default {d:?} of a choice", p.name),
            }
        }
    }
    // Every param that took one of a list of strings before the enums (StyLit's two
    // nodes share `uniformity`, the staged and fused stage 5 `window` and `fill`; the
    // keyframe, mask and fused cleaning nodes `thresholds`), and the 8 of the
    // registration nodes (case, filter ×2, outside, prefilter ×3, method), and the
    // relief nodes' `linear_term` ×2, `energy` ×2 and `alpha_rule`, and the rigid
    // nodes' `preset` ×2 and `method`.
    assert_eq!(n, 40, "choice params across the library");
}

/// Line and column (1-based) of `needle` in `text`.
fn line_col(text: &str, needle: &str) -> (usize, usize) {
    let at = text.find(needle).expect("needle");
    let line = text[..at].matches('\n').count() + 1;
    let col = at - text[..at].rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, col)
}

#[test]
fn a_misnamed_choice_is_a_located_error_listing_the_valid_names() {
    let dir = tempfile::tempdir().unwrap();
    let text = "Graph(version: 1, nodes: {\n  \"img\": Node(op: \"gen.pattern\", params: (width: 8, kind: \"disk\")),\n}, outputs: {\"x\": \"img.image\"})\n";
    let path = dir.path().join("g.ron");
    std::fs::write(&path, text).unwrap();
    let loaded = session::load(&path, &[], DocLimits::default()).unwrap();
    let diags = match validate::validate(&loaded.doc, &crate::registry()) {
        Ok(_) => panic!("a misnamed choice validated"),
        Err(d) => d,
    };
    let msg = diags.render(&loaded.sources, false);
    let (line, col) = line_col(text, "\"disk\"");
    let at = format!("g.ron:{line}:{col}: error: node `img`, `kind`: ");
    assert!(msg.contains(&at), "{msg}\nlacks {at}");
    for name in PatternKind::NAMES {
        assert!(msg.contains(&format!("\"{name}\"")), "{msg}\nlacks {name}");
    }
    assert!(msg.contains("did you mean \"disks\"?"), "{msg}");
}
