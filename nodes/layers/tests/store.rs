//! RLE layer store: exact round trips, sparsity, and replay of the whole video.
mod support;

use inkgraph_layers::*;
use proptest::prelude::*;
use support::*;

fn video(w: usize, h: usize, n: usize, seed: u64) -> Vec<Raster> {
    to_f32(&quantize8(&pd_video(
        &canvas(w, h),
        &random_pd_strokes(w, h, n, seed),
    )))
}

#[test]
fn dense_layer_round_trip_is_bit_exact() {
    let (w, h) = (37, 29);
    let frames = video(w, h, 6, 11);
    for m in [
        Method::ClosestPaint(ClosestPaintParams::default()),
        Method::KubelkaMunk,
        Method::KubelkaMunkMix(KmMixParams::default()),
    ] {
        let d = decompose_video(&frames, &m).unwrap();
        let (mix_layers, _) = km_mix_decompose(&frames, &KmMixParams::default()).unwrap();
        for k in 0..d.stack.len() {
            let (b, a) = (&frames[k], &frames[k + 1]);
            let bits: Vec<u32> = match m.model() {
                LayerModel::KubelkaMunk => {
                    let orig = km_decompose(b, a).unwrap();
                    let back: Raster = d.stack.dense_layer(k).unwrap();
                    assert_eq!(orig.data.len(), back.data.len());
                    orig.data
                        .as_slice()
                        .iter()
                        .zip(&back.data)
                        .for_each(|(x, y)| assert_eq!(x.to_bits(), y.to_bits()));
                    vec![]
                }
                LayerModel::KubelkaMunkMix => {
                    let back: Raster = d.stack.dense_layer(k).unwrap();
                    mix_layers[k]
                        .data
                        .iter()
                        .zip(&back.data)
                        .for_each(|(x, y)| assert_eq!(x.to_bits(), y.to_bits(), "layer {k}"));
                    vec![]
                }
                LayerModel::PorterDuff => {
                    let back: Raster = d.stack.dense_layer(k).unwrap();
                    back.data.iter().map(|v| v.to_bits()).collect()
                }
            };
            // The stored layer is the decomposition's, with every pixel that adds
            // nothing (alpha 0) stored as the canonical zero.
            if let Method::ClosestPaint(p) = m {
                let orig = closest_paint(b, a, &p).unwrap().0.data.clone();
                assert!(!bits.is_empty(), "layer {k}");
                let ob: Vec<u32> = orig
                    .chunks_exact(4)
                    .flat_map(|px| {
                        if px[3] > 0.0 {
                            px.to_vec()
                        } else {
                            vec![0.0; 4]
                        }
                    })
                    .map(|v| v.to_bits())
                    .collect();
                assert_eq!(ob, bits, "layer {k}");
            }
        }
        let bytes = d.stack.to_bytes();
        assert_eq!(bytes.len(), d.stack.stored_bytes());
        assert_eq!(LayerStack::from_bytes(&bytes).unwrap(), d.stack);
    }
}

#[test]
fn sparse_strokes_store_smaller_than_dense() {
    let (w, h) = (120, 90);
    let frames = video(w, h, 8, 5);
    let d = decompose_video(
        &frames,
        &Method::ClosestPaint(ClosestPaintParams::default()),
    )
    .unwrap();
    let (s, dense) = (d.stack.stored_bytes(), d.stack.dense_bytes());
    eprintln!(
        "stored {s} bytes vs dense {dense} bytes ({:.1}%)",
        100.0 * s as f64 / dense as f64
    );
    assert!(s * 3 < dense, "stored {s} vs dense {dense}");
    let km = decompose_video(&frames, &Method::KubelkaMunk).unwrap();
    assert!(km.stack.stored_bytes() * 3 < km.stack.dense_bytes());
}

#[test]
fn replay_of_all_layers_reproduces_last_frame() {
    let (w, h) = (64, 48);
    let frames = video(w, h, 10, 21);
    let last = &frames[frames.len() - 1];
    let sa = decompose_video(&frames, &Method::SmallAlpha(Default::default())).unwrap();
    let re = composite_range(&sa.stack, &frames[0], 0..sa.stack.len()).unwrap();
    assert!(
        max_abs_diff(&re, last) < 1e-5,
        "SMALL-ALPHA {}",
        max_abs_diff(&re, last)
    );
    let cp = decompose_video(&frames, &Method::ClosestPaint(Default::default())).unwrap();
    let re = composite_range(&cp.stack, &frames[0], 0..cp.stack.len()).unwrap();
    // Each layer reproduces its frame within half a quantization step; errors only shrink
    // under later "over"s, so the replay stays within quantization.
    let err = max_abs_diff(&re, last);
    eprintln!("CLOSEST-PAINT replay max error {:.3}/255", err * 255.0);
    assert!(err <= 1.0 / 255.0, "CLOSEST-PAINT {}/255", err * 255.0);
    assert!(max_abs_diff(&quantized(&re, 255), last) * 255.0 <= 1.0 + 1e-4);
    let km = decompose_video(&frames, &Method::KubelkaMunk).unwrap();
    let re = composite_range(&km.stack, &frames[0], 0..km.stack.len()).unwrap();
    assert!(max_abs_diff(&re, last) < 1e-4);
    let mix = decompose_video(&frames, &Method::KubelkaMunkMix(Default::default())).unwrap();
    let re = composite_range(&mix.stack, &frames[0], 0..mix.stack.len()).unwrap();
    assert!(max_abs_diff(&re, last) < 1e-4);
    // A sub-range [t0, t1) over frame t0 gives frame t1.
    let re = composite_range(&sa.stack, &frames[3], 3..7).unwrap();
    assert!(max_abs_diff(&re, &frames[7]) < 1e-5);
    assert!(composite_range(&sa.stack, &frames[0], 3..99).is_err());
}

#[test]
fn empty_layers_and_bboxes() {
    let (w, h) = (20, 10);
    let mut st = LayerStack::new(LayerModel::PorterDuff, w, h).unwrap();
    st.push(&filled_raster(w, h, &[0.3, 0.2, 0.1, 0.0]).unwrap(), 0.0)
        .unwrap();
    assert_eq!(st.layer(0).unwrap().pixel_count(), 0);
    let mut l = filled_raster(w, h, &[0.0; 4]).unwrap();
    l.pixel_mut(3, 2).copy_from_slice(&[1.0, 0.0, 0.0, 0.5]);
    l.pixel_mut(4, 2).copy_from_slice(&[1.0, 0.0, 0.0, 0.5]);
    l.pixel_mut(17, 7).copy_from_slice(&[0.0, 1.0, 0.0, 1.0]);
    st.push(&l, 1.0).unwrap();
    let s = st.layer(1).unwrap();
    assert_eq!(
        s.bbox(),
        BBox {
            x0: 3,
            y0: 2,
            width: 15,
            height: 6
        }
    );
    assert_eq!((s.pixel_count(), s.run_count()), (3, 2));
    assert_eq!(st.dense_layer::<f32>(1).unwrap(), l);
    assert!(st
        .push(&filled_raster(w, h, &[0.0; 6]).unwrap(), 2.0)
        .is_err());
    assert!(st
        .push(&filled_raster(w + 1, h, &[0.0; 4]).unwrap(), 2.0)
        .is_err());
    assert!(st.push(&l, f64::NAN).is_err());
    // Regression (single-pass encode): non-finite values are still rejected, with location.
    let mut nan = l.clone();
    nan.pixel_mut(7, 4)
        .copy_from_slice(&[0.0, f32::NAN, 0.0, 0.5]);
    let e = st.push(&nan, 2.0).unwrap_err().to_string();
    assert!(e.contains("layer 2") && e.contains("(7, 4)"), "{e}");
    let enc = st.encode(&l, 3.0).unwrap();
    st.push_encoded(enc.clone()).unwrap();
    assert_eq!(st.layer(2).unwrap(), &enc);
    let mut tiny = LayerStack::new(LayerModel::PorterDuff, 5, 5).unwrap();
    assert!(tiny.push_encoded(enc).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn random_sparse_layers_round_trip(pixels in prop::collection::vec((0usize..23, 0usize..17, 0.0f32..1.0, 0.0f32..=1.0), 0..60)) {
        let (w, h) = (23, 17);
        let mut l = filled_raster(w, h, &[0.0; 4]).unwrap();
        for &(x, y, p, a) in &pixels {
            l.pixel_mut(x, y).copy_from_slice(&[p, 1.0 - p, p * 0.5, a]);
        }
        let mut st = LayerStack::new(LayerModel::PorterDuff, w, h).unwrap();
        st.push(&l, 4.5).unwrap();
        let back: Raster = st.dense_layer(0).unwrap();
        for (o, b) in l.data.chunks_exact(4).zip(back.data.chunks_exact(4)) {
            if o[3] > 0.0 { prop_assert_eq!(o, b); } else { prop_assert_eq!(b, &[0.0f32; 4][..]); }
        }
        let bytes = st.to_bytes();
        prop_assert_eq!(LayerStack::from_bytes(&bytes).unwrap(), st);
    }

    #[test]
    fn corrupt_bytes_never_panic(cut in 0usize..400, flip in 0usize..400, bit in 0u8..8) {
        let (w, h) = (16, 12);
        let frames = video(w, h, 3, 2);
        let d = decompose_video(&frames, &Method::SmallAlpha(Default::default())).unwrap();
        let mut bytes = d.stack.to_bytes();
        if flip < bytes.len() { bytes[flip] ^= 1 << bit; }
        let _ = LayerStack::from_bytes(&bytes);
        let n = cut.min(bytes.len());
        let _ = LayerStack::from_bytes(&bytes[..n]);
        if n < bytes.len() { prop_assert!(LayerStack::from_bytes(&bytes[..n]).is_err()); }
    }
}
