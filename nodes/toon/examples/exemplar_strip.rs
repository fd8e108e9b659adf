//! Generates exemplar frames of a puppet along a BVH clip with the default artist model and
//! writes a strip with the segmentation below: `cargo run --release -p inkgraph-toon
//! --example exemplar_strip -- CLIP.bvh JOINT_MAP.ron PUPPET_DIR OUT.png [FRAMES...]`.

#[path = "pose_puppet.rs"]
#[allow(dead_code)]
mod pose_puppet;

fn main() {
    pose_puppet::run(true);
}
