//! The two-branch embedding network of the paper (no shared weights).
//!
//! * Image branch: a ResNet50 trunk whose layer4 lost its last bottleneck,
//!   then an added block (1×1 conv 2048→512, BN, 3×3 conv 512→512). Each
//!   128×128 view gives a 512×4×4 map; nothing is pooled. The four views'
//!   maps are flattened and concatenated (4×8192), then BN → ReLU → FC 1024
//!   → BN → ReLU → FC 16.
//! * Tile branch: a ResNet18 trunk with the same surgery (added block 3×3
//!   conv, BN, ReLU, 3×3 conv), then 8192 → BN → ReLU → FC 512 → BN → ReLU →
//!   FC 16.
//! * Both outputs are L2-normalised and scaled by 32.
//!
//! Variable names follow torchvision (`conv1`, `bn1`, `layer1.0.conv1`, …)
//! under `image.trunk.` and `tile.trunk.`, so ImageNet / Places365 weights
//! converted to safetensors load by name ([`Embedder::load_trunk_weights`]).

use std::path::Path;

use tch::nn;
use tch::{Kind, Tensor};

use super::TrainError;

/// The radius of the hypersphere the descriptors live on.
pub const EMBED_SCALE: f64 = 32.0;
/// Descriptor dimension.
pub const EMBED_DIM: i64 = 16;

/// Residual block type of a trunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockKind {
    /// Two 3×3 convs (ResNet18/34).
    Basic,
    /// 1×1, 3×3, 1×1 with expansion 4 (ResNet50+).
    Bottleneck,
}

/// The block added after the truncated layer4.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AddedBlock {
    /// Image branch: 1×1 conv, BN, 3×3 conv.
    Image,
    /// Tile branch: 3×3 conv, BN, ReLU, 3×3 conv.
    Tile,
}

/// The shape of one branch's convolutional trunk.
#[derive(Debug, Clone, PartialEq)]
pub struct TrunkSpec {
    /// Residual block type.
    pub block: BlockKind,
    /// Planes of layer1..layer4 (stem width = `widths[0]`).
    pub widths: [i64; 4],
    /// Blocks in layer1..layer4, after the surgery (layer4 already short one).
    pub blocks: [i64; 4],
    /// The added block.
    pub added: AddedBlock,
    /// Channels out of the added block.
    pub out_channels: i64,
}

/// One branch: trunk, projection width, input side.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchSpec {
    /// The trunk.
    pub trunk: TrunkSpec,
    /// Width of the hidden FC layer of the projection.
    pub hidden: i64,
}

/// A whole model preset.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    /// Preset name (`paper`, `tiny`).
    pub name: String,
    /// Input side in pixels of tiles and of each view.
    pub input_px: i64,
    /// The image (4-view) branch.
    pub image: BranchSpec,
    /// The map-tile branch.
    pub tile: BranchSpec,
}

impl ModelSpec {
    /// The paper's model: ResNet50 / ResNet18 with the surgery, 128 px.
    pub fn paper() -> Self {
        ModelSpec {
            name: "paper".into(),
            input_px: 128,
            image: BranchSpec {
                trunk: TrunkSpec {
                    block: BlockKind::Bottleneck,
                    widths: [64, 128, 256, 512],
                    blocks: [3, 4, 6, 2],
                    added: AddedBlock::Image,
                    out_channels: 512,
                },
                hidden: 1024,
            },
            tile: BranchSpec {
                trunk: TrunkSpec {
                    block: BlockKind::Basic,
                    widths: [64, 128, 256, 512],
                    blocks: [2, 2, 2, 1],
                    added: AddedBlock::Tile,
                    out_channels: 512,
                },
                hidden: 512,
            },
        }
    }

    /// A CPU-sized model of the same structure: one basic block per layer,
    /// narrow widths, 64 px inputs (2×2 maps).
    pub fn tiny() -> Self {
        let trunk = |added| TrunkSpec {
            block: BlockKind::Basic,
            widths: [16, 32, 64, 128],
            blocks: [1, 1, 1, 1],
            added,
            out_channels: 32,
        };
        ModelSpec {
            name: "tiny".into(),
            input_px: 64,
            image: BranchSpec {
                trunk: trunk(AddedBlock::Image),
                hidden: 128,
            },
            tile: BranchSpec {
                trunk: trunk(AddedBlock::Tile),
                hidden: 64,
            },
        }
    }

    /// The preset of the given name.
    pub fn preset(name: &str) -> Result<Self, TrainError> {
        match name {
            "paper" => Ok(Self::paper()),
            "tiny" => Ok(Self::tiny()),
            other => Err(TrainError::Config(format!(
                "unknown preset `{other}`; use `paper` or `tiny`"
            ))),
        }
    }

    /// Side of the trunk's output map (the trunk downsamples by 32).
    pub fn map_side(&self) -> i64 {
        self.input_px / 32
    }
}

fn conv(p: nn::Path, c_in: i64, c_out: i64, k: i64, stride: i64) -> nn::Conv2D {
    let cfg = nn::ConvConfig {
        stride,
        padding: k / 2,
        bias: false,
        ..Default::default()
    };
    nn::conv2d(p, c_in, c_out, k, cfg)
}

fn bn2d(p: nn::Path, c: i64) -> nn::BatchNorm {
    nn::batch_norm2d(p, c, Default::default())
}

fn downsample(p: nn::Path, c_in: i64, c_out: i64, stride: i64) -> Option<nn::SequentialT> {
    (stride != 1 || c_in != c_out).then(|| {
        nn::seq_t()
            .add(conv(&p / "0", c_in, c_out, 1, stride))
            .add(bn2d(&p / "1", c_out))
    })
}

/// A residual block; returns it and its output channels.
fn block(
    p: nn::Path,
    kind: BlockKind,
    c_in: i64,
    planes: i64,
    stride: i64,
) -> (nn::FuncT<'static>, i64) {
    let (branch, out) = match kind {
        BlockKind::Basic => (
            nn::seq_t()
                .add(conv(&p / "conv1", c_in, planes, 3, stride))
                .add(bn2d(&p / "bn1", planes))
                .add_fn(|xs| xs.relu())
                .add(conv(&p / "conv2", planes, planes, 3, 1))
                .add(bn2d(&p / "bn2", planes)),
            planes,
        ),
        BlockKind::Bottleneck => (
            nn::seq_t()
                .add(conv(&p / "conv1", c_in, planes, 1, 1))
                .add(bn2d(&p / "bn1", planes))
                .add_fn(|xs| xs.relu())
                .add(conv(&p / "conv2", planes, planes, 3, stride))
                .add(bn2d(&p / "bn2", planes))
                .add_fn(|xs| xs.relu())
                .add(conv(&p / "conv3", planes, planes * 4, 1, 1))
                .add(bn2d(&p / "bn3", planes * 4)),
            planes * 4,
        ),
    };
    let down = downsample(&p / "downsample", c_in, out, stride);
    let f = nn::func_t(move |xs, train| {
        let ys = xs.apply_t(&branch, train);
        let skip = match &down {
            Some(d) => xs.apply_t(d, train),
            None => xs.shallow_clone(),
        };
        (skip + ys).relu()
    });
    (f, out)
}

/// The truncated ResNet trunk plus the added block ("layer5").
fn trunk(p: nn::Path, spec: &TrunkSpec) -> nn::SequentialT {
    let stem = spec.widths[0];
    let conv1 = conv(&p / "conv1", 3, stem, 7, 2);
    let bn1 = bn2d(&p / "bn1", stem);
    let mut seq = nn::seq_t()
        .add(conv1)
        .add(bn1)
        .add_fn(|xs| xs.relu().max_pool2d([3, 3], [2, 2], [1, 1], [1, 1], false));
    let mut c = stem;
    for (layer, (&planes, &count)) in spec.widths.iter().zip(&spec.blocks).enumerate() {
        let lp = &p / format!("layer{}", layer + 1);
        for b in 0..count {
            let stride = if layer > 0 && b == 0 { 2 } else { 1 };
            let (f, out) = block(&lp / b, spec.block, c, planes, stride);
            seq = seq.add(f);
            c = out;
        }
    }
    let l5 = &p / "layer5";
    let o = spec.out_channels;
    match spec.added {
        AddedBlock::Image => seq
            .add(conv(&l5 / "0", c, o, 1, 1))
            .add(bn2d(&l5 / "1", o))
            .add(conv(&l5 / "2", o, o, 3, 1)),
        AddedBlock::Tile => seq
            .add(conv(&l5 / "0", c, o, 3, 1))
            .add(bn2d(&l5 / "1", o))
            .add_fn(|xs| xs.relu())
            .add(conv(&l5 / "3", o, o, 3, 1)),
    }
}

/// The projection: BN → ReLU → FC hidden → BN → ReLU → FC 16, then the
/// L2 normalisation onto the radius-32 sphere.
fn projection(p: nn::Path, in_dim: i64, hidden: i64) -> nn::SequentialT {
    nn::seq_t()
        .add(nn::batch_norm1d(&p / "bn1", in_dim, Default::default()))
        .add_fn(|xs| xs.relu())
        .add(nn::linear(&p / "fc1", in_dim, hidden, Default::default()))
        .add(nn::batch_norm1d(&p / "bn2", hidden, Default::default()))
        .add_fn(|xs| xs.relu())
        .add(nn::linear(
            &p / "fc2",
            hidden,
            EMBED_DIM,
            Default::default(),
        ))
        .add_fn(sphere)
}

/// L2-normalises each row and scales it by [`EMBED_SCALE`].
pub fn sphere(xs: &Tensor) -> Tensor {
    let norm = xs
        .norm_scalaropt_dim(2.0, [1i64].as_slice(), true)
        .clamp_min(1e-12);
    xs / norm * EMBED_SCALE
}

/// The two branches. Built into a caller's [`nn::VarStore`].
#[derive(Debug)]
pub struct Embedder {
    /// The preset it was built from.
    pub spec: ModelSpec,
    image_trunk: nn::SequentialT,
    image_proj: nn::SequentialT,
    tile_trunk: nn::SequentialT,
    tile_proj: nn::SequentialT,
}

impl Embedder {
    /// Builds the model under `root` (variables `image.*`, `tile.*`).
    pub fn new(root: &nn::Path, spec: ModelSpec) -> Self {
        let side = spec.map_side();
        let feat = |b: &BranchSpec| b.trunk.out_channels * side * side;
        let image_trunk = trunk(root / "image" / "trunk", &spec.image.trunk);
        let image_proj = projection(
            root / "image" / "proj",
            4 * feat(&spec.image),
            spec.image.hidden,
        );
        let tile_trunk = trunk(root / "tile" / "trunk", &spec.tile.trunk);
        let tile_proj = projection(root / "tile" / "proj", feat(&spec.tile), spec.tile.hidden);
        Embedder {
            spec,
            image_trunk,
            image_proj,
            tile_trunk,
            tile_proj,
        }
    }

    /// The image trunk's map of a batch of views `[n, 3, s, s]`.
    pub fn image_map(&self, views: &Tensor, train: bool) -> Tensor {
        views.apply_t(&self.image_trunk, train)
    }

    /// The tile trunk's map of a batch of tiles `[n, 3, s, s]`.
    pub fn tile_map(&self, tiles: &Tensor, train: bool) -> Tensor {
        tiles.apply_t(&self.tile_trunk, train)
    }

    /// Descriptors `[n, 16]` of 4-images `[n, 4, 3, s, s]` (views F, L, R, B).
    pub fn embed_images(&self, views: &Tensor, train: bool) -> Tensor {
        let (n, v, c, h, w) = views.size5().expect("views must be [n, 4, 3, s, s]");
        assert_eq!(v, 4, "a 4-image has four views");
        // All 4n views go through the trunk together; each sample's four
        // flattened maps are then concatenated in F, L, R, B order.
        let maps = self.image_map(&views.reshape([n * v, c, h, w]), train);
        maps.reshape([n, -1]).apply_t(&self.image_proj, train)
    }

    /// Descriptors `[n, 16]` of tiles `[n, 3, s, s]`.
    pub fn embed_tiles(&self, tiles: &Tensor, train: bool) -> Tensor {
        let n = tiles.size()[0];
        self.tile_map(tiles, train)
            .reshape([n, -1])
            .apply_t(&self.tile_proj, train)
    }

    /// Copies pretrained trunk weights (torchvision names, safetensors) into
    /// `vs` under `prefix` (`image.trunk` or `tile.trunk`). Tensors of other
    /// names or shapes (the removed block, `fc`) are skipped. Returns how
    /// many variables were set; it is an error when none match.
    pub fn load_trunk_weights(
        vs: &nn::VarStore,
        prefix: &str,
        file: &Path,
    ) -> Result<usize, TrainError> {
        let weights = Tensor::read_safetensors(file).map_err(|e| TrainError::Weights {
            path: file.to_path_buf(),
            reason: e.to_string(),
        })?;
        let vars = vs.variables();
        let mut set = 0;
        tch::no_grad(|| {
            for (name, value) in &weights {
                let name = name.strip_prefix("module.").unwrap_or(name);
                if let Some(var) = vars.get(&format!("{prefix}.{name}"))
                    && var.size() == value.size()
                {
                    let mut var = var.shallow_clone();
                    var.copy_(&value.to_kind(Kind::Float));
                    set += 1;
                }
            }
        });
        if set == 0 {
            return Err(TrainError::Weights {
                path: file.to_path_buf(),
                reason: format!(
                    "no tensor matches a variable under `{prefix}` (expected torchvision names like conv1.weight)"
                ),
            });
        }
        Ok(set)
    }
}
