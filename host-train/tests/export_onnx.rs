//! ONNX export/import of the actor against veer-core's f32 inference and tract.

use prost::Message;
use tract_onnx::pb;
use veer_core::policy::actor::Actor;
use veer_train::export::onnx::{export, import, run_tract};
use veer_train::export::ActorParams;

fn lcg(n: usize, seed: u64, scale: f32) -> Vec<f32> {
    let mut rng = veer_testkit::Lcg(seed);
    (0..n).map(|_| rng.centered() * scale).collect()
}

fn actor(widths: &[u16], seed: u64) -> ActorParams {
    let n = veer_core::policy::weights::param_count(widths);
    ActorParams {
        model: "point-mass".into(),
        widths: widths.to_vec(),
        params: lcg(n, seed, 0.3),
    }
}

#[test]
fn tract_on_exported_onnx_matches_veer_core_on_1000_observations() {
    let a = actor(&[20, 128, 128, 2], 11);
    let file = a.to_weights_file().unwrap();
    let core_actor = Actor::from_bytes(&file).unwrap();
    let onnx = export(&a).unwrap();
    let obs = lcg(20 * 1000, 5, 6.0);
    let tract = run_tract(&onnx, 20, &obs).unwrap();
    assert_eq!(tract.len(), 2000);
    let mut worst = 0.0f32;
    for (x, t) in obs.chunks_exact(20).zip(tract.chunks_exact(2)) {
        let mut y = [0.0f32; 2];
        core_actor.forward(x, &mut y).unwrap();
        worst = worst.max((y[0] - t[0]).abs()).max((y[1] - t[1]).abs());
    }
    assert!(worst <= 1e-5, "max |veer-core − tract| = {worst}");
    // Round trips are exact.
    assert_eq!(import(&onnx, "point-mass").unwrap(), a);
    assert_eq!(ActorParams::from_weights_file(&file).unwrap(), a);
}

/// Rewrites an exported model the way other exporters write linear layers.
fn rewrite(onnx: &[u8], style: &str) -> Vec<u8> {
    let mut m = pb::ModelProto::decode(onnx).unwrap();
    let g = m.graph.as_mut().unwrap();
    let mut nodes = Vec::new();
    for n in g.node.drain(..) {
        if n.op_type != "Gemm" {
            nodes.push(n);
            continue;
        }
        let (x, w, b, z) = (
            n.input[0].clone(),
            n.input[1].clone(),
            n.input[2].clone(),
            n.output[0].clone(),
        );
        // Transpose the initializer W [out, in] → [in, out].
        let t = g.initializer.iter_mut().find(|t| t.name == w).unwrap();
        let (o, i) = (t.dims[0] as usize, t.dims[1] as usize);
        let vals: Vec<f32> = t
            .raw_data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let mut tr = vec![0.0f32; vals.len()];
        for r in 0..o {
            for c in 0..i {
                tr[c * o + r] = vals[r * i + c];
            }
        }
        t.raw_data.clear();
        t.float_data = tr;
        t.dims = vec![i as i64, o as i64];
        match style {
            "matmul" => {
                let mm = format!("{z}_mm");
                nodes.push(pb::NodeProto {
                    op_type: "MatMul".into(),
                    input: vec![x, w],
                    output: vec![mm.clone()],
                    ..Default::default()
                });
                nodes.push(pb::NodeProto {
                    op_type: "Add".into(),
                    input: vec![mm, b],
                    output: vec![z],
                    ..Default::default()
                });
            }
            _ => nodes.push(pb::NodeProto {
                op_type: "Gemm".into(),
                input: vec![x, w, b],
                output: vec![z],
                ..Default::default()
            }),
        }
    }
    g.node = nodes;
    m.encode_to_vec()
}

#[test]
fn imports_matmul_add_and_untransposed_gemm() {
    let a = actor(&[21, 32, 16, 2], 3);
    let onnx = export(&a).unwrap();
    for style in ["matmul", "gemm"] {
        let other = rewrite(&onnx, style);
        let back = import(&other, "point-mass").unwrap();
        assert_eq!(back, a, "{style}");
        // tract agrees the rewritten model computes the same function.
        let obs = lcg(21 * 4, 9, 4.0);
        let (y0, y1) = (
            run_tract(&onnx, 21, &obs).unwrap(),
            run_tract(&other, 21, &obs).unwrap(),
        );
        for (p, q) in y0.iter().zip(&y1) {
            assert!((p - q).abs() < 1e-5);
        }
    }
}

#[test]
fn rejects_what_is_not_a_veer_actor() {
    assert!(import(b"not a protobuf at all \xff\xff", "x").is_err());
    let a = actor(&[20, 8, 2], 1);
    let mut m = pb::ModelProto::decode(&export(&a).unwrap()[..]).unwrap();
    for n in &mut m.graph.as_mut().unwrap().node {
        if n.op_type == "Relu" {
            n.op_type = "Sigmoid".into();
        }
    }
    let err = import(&m.encode_to_vec(), "x").unwrap_err().to_string();
    assert!(err.contains("Sigmoid"), "{err}");
    // Wrong output width is caught by the shape check.
    let three = ActorParams {
        widths: vec![20, 3],
        params: vec![0.0; 63],
        ..a
    };
    assert!(export(&three).is_err());
}
