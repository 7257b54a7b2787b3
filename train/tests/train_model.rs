//! Shapes of both paper branches at 128 px, and bit-exact checkpoints.

use tch::{Device, Kind, Tensor, nn};
use yah_train::augment::AugmentSpec;
use yah_train::batch::make_batch;
use yah_train::model::{Embedder, ModelSpec};
use yah_train::synthetic::SyntheticSource;
use yah_train::{TrainConfig, Trainer};

fn norms(t: &Tensor) -> Vec<f64> {
    Vec::try_from(
        t.norm_scalaropt_dim(2.0, [1i64].as_slice(), false)
            .to_kind(Kind::Double),
    )
    .unwrap()
}

#[test]
fn paper_branches_have_the_papers_shapes_at_128_px() {
    tch::set_num_threads(1);
    tch::manual_seed(0);
    let vs = nn::VarStore::new(Device::Cpu);
    let m = Embedder::new(&vs.root(), ModelSpec::paper());
    let opts = (Kind::Float, Device::Cpu);
    tch::no_grad(|| {
        let views = Tensor::randn([2, 4, 3, 128, 128], opts);
        // Each view: a 512×4×4 map, nothing pooled.
        assert_eq!(m.image_map(&views.get(0), false).size(), [4, 512, 4, 4]);
        let y = m.embed_images(&views, true);
        assert_eq!(y.size(), [2, 16]);
        let tiles = Tensor::randn([2, 3, 128, 128], opts);
        assert_eq!(m.tile_map(&tiles, false).size(), [2, 512, 4, 4]);
        let x = m.embed_tiles(&tiles, true);
        assert_eq!(x.size(), [2, 16]);
        // Eval mode works on a single sample.
        assert_eq!(m.embed_tiles(&tiles.narrow(0, 0, 1), false).size(), [1, 16]);
        for n in norms(&x).into_iter().chain(norms(&y)) {
            assert!((n - 32.0).abs() < 1e-3, "descriptor norm {n}");
        }
    });
    let vars = vs.variables();
    // The projections take 4×8192 and 8192 inputs.
    assert_eq!(vars["image.proj.fc1.weight"].size(), [1024, 4 * 8192]);
    assert_eq!(vars["tile.proj.fc1.weight"].size(), [512, 8192]);
    // Surgery: layer4 lost its last block; the added blocks are there.
    assert!(vars.contains_key("image.trunk.layer4.1.conv3.weight"));
    assert!(!vars.contains_key("image.trunk.layer4.2.conv1.weight"));
    assert!(!vars.contains_key("tile.trunk.layer4.1.conv1.weight"));
    assert_eq!(
        vars["image.trunk.layer5.0.weight"].size(),
        [512, 2048, 1, 1]
    );
    assert_eq!(vars["image.trunk.layer5.2.weight"].size(), [512, 512, 3, 3]);
    assert_eq!(vars["tile.trunk.layer5.0.weight"].size(), [512, 512, 3, 3]);
    assert_eq!(vars["tile.trunk.layer5.3.weight"].size(), [512, 512, 3, 3]);
    // No shared weights: every variable belongs to exactly one branch.
    assert!(
        vars.keys()
            .all(|k| k.starts_with("image.") ^ k.starts_with("tile."))
    );
}

#[test]
fn pretrained_trunk_weights_load_by_torchvision_name() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("r18.safetensors");
    let w = Tensor::ones([16, 3, 7, 7], (Kind::Float, Device::Cpu)) * 0.5;
    let fc = Tensor::zeros([10, 128], (Kind::Float, Device::Cpu));
    Tensor::write_safetensors(&[("conv1.weight", &w), ("fc.weight", &fc)], &file).unwrap();
    let vs = nn::VarStore::new(Device::Cpu);
    let _m = Embedder::new(&vs.root(), ModelSpec::tiny());
    assert_eq!(
        Embedder::load_trunk_weights(&vs, "tile.trunk", &file).unwrap(),
        1
    );
    assert_eq!(vs.variables()["tile.trunk.conv1.weight"], w);
    let err =
        Embedder::load_trunk_weights(&vs, "image.trunk", &dir.path().join("missing.safetensors"));
    assert!(err.unwrap_err().to_string().contains("missing.safetensors"));
}

#[test]
fn checkpoint_round_trip_is_bit_exact_and_resumes_identically() {
    tch::set_num_threads(1);
    let cfg = TrainConfig::default();
    let src = SyntheticSource::new(10, 1, 128, 64);
    let spec = AugmentSpec {
        input_px: 64,
        erase_p: 0.75,
    };
    let ids: Vec<usize> = (0..10).collect();
    let b1 = make_batch(&src, &ids, 2, &spec, 1).unwrap();
    let b2 = make_batch(&src, &ids, 2, &spec, 2).unwrap();
    let mut a = Trainer::new(ModelSpec::tiny(), &cfg, 5, Device::Cpu);
    a.step(&b1, 1e-3);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.safetensors");
    a.save(&path).unwrap();
    // A differently initialised trainer becomes the same after loading.
    let mut b = Trainer::new(ModelSpec::tiny(), &cfg, 6, Device::Cpu);
    b.load(&path).unwrap();
    assert_eq!(b.state, a.state);
    let (va, vb) = (a.vs.variables(), b.vs.variables());
    assert_eq!(va.len(), vb.len());
    for (k, t) in &va {
        assert!(t.equal(&vb[k]), "{k} differs after loading");
    }
    let again = dir.path().join("b.safetensors");
    b.save(&again).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap(),
        "same state, same bytes"
    );
    // One more step on both (Adam moments restored too): identical.
    let la = a.step(&b2, 1e-3);
    let lb = b.step(&b2, 1e-3);
    assert_eq!(la.terms, lb.terms);
    let (va, vb) = (a.vs.variables(), b.vs.variables());
    for (k, t) in &va {
        assert!(t.equal(&vb[k]), "{k} differs after a resumed step");
    }
    // A checkpoint of another preset is refused with the file named.
    let mut other = ModelSpec::tiny();
    other.tile.hidden = 32;
    let mut p = Trainer::new(other, &cfg, 5, Device::Cpu);
    let err = p.load(&path).unwrap_err().to_string();
    assert!(
        err.contains("a.safetensors") && err.contains("preset"),
        "{err}"
    );
}
