#!/usr/bin/env python3
"""Independent PyTorch reference of the Mapper model, written from
shared/spec/mapper-model.md only (no MIA / DINOv2 / OrienterNet code).

It builds a reduced configuration with random, non-trivial weights, saves
them as safetensors and as a Lightning-style .ckpt, preprocesses a real
photo and writes every intermediate as .npy golden files for the Rust tests
in crates/mapper/tests/. See README.md beside this file.
"""

import argparse
import json
import math
import os
import time
from collections import OrderedDict

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

torch.set_grad_enabled(False)

# Reduced model: every dimension the Rust loader derives from shapes differs
# from ViT-B so a hard-coded width would fail. Heads = embed / 64 = 2.
SMALL = dict(embed=128, depth=2, mlp=128, patch=14, registers=4, grid=37,
             latent=16, bins=32, widths=(8, 16, 32), classes=6)
VIT_B = dict(embed=768, depth=12, mlp=3072, patch=14, registers=4, grid=37,
             latent=128, bins=32, widths=(64, 128, 256), classes=6)

MEAN = [0.485, 0.456, 0.406]
STD = [0.229, 0.224, 0.225]
Z_MAX, X_MAX, PPM = 50.0, 25.0, 2.0
SCALE_RANGE = (0.0, 9.0)


class HParams:
    """Stands in for Lightning's hyper-parameters: a class the Rust loader
    cannot import, pickled by reference to this __main__ module."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


class ConfigNode(dict):
    """A dict subclass, like OmegaConf's containers."""


# --------------------------------------------------------------------------
# DINOv2-style ViT with registers


class LayerScale(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.gamma = nn.Parameter(torch.ones(dim))

    def forward(self, x):
        return x * self.gamma


class Attention(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.heads = dim // 64
        self.qkv = nn.Linear(dim, 3 * dim)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x):
        b, n, c = x.shape
        d = c // self.heads
        qkv = self.qkv(x).reshape(b, n, 3, self.heads, d).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0] * d ** -0.5, qkv[1], qkv[2]
        attn = (q @ k.transpose(-2, -1)).softmax(dim=-1)
        out = (attn @ v).transpose(1, 2).reshape(b, n, c)
        return self.proj(out)


class Mlp(nn.Module):
    def __init__(self, dim, hidden):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.fc2 = nn.Linear(hidden, dim)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x)))  # exact erf GELU


class Block(nn.Module):
    def __init__(self, dim, hidden):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=1e-6)
        self.attn = Attention(dim)
        self.ls1 = LayerScale(dim)
        self.norm2 = nn.LayerNorm(dim, eps=1e-6)
        self.mlp = Mlp(dim, hidden)
        self.ls2 = LayerScale(dim)

    def forward(self, x):
        x = x + self.ls1(self.attn(self.norm1(x)))
        return x + self.ls2(self.mlp(self.norm2(x)))


class PatchEmbed(nn.Module):
    def __init__(self, dim, patch):
        super().__init__()
        self.proj = nn.Conv2d(3, dim, patch, patch)


class Backbone(nn.Module):
    def __init__(self, c):
        super().__init__()
        e, g, r = c["embed"], c["grid"], c["registers"]
        self.grid = g
        self.cls_token = nn.Parameter(torch.zeros(1, 1, e))
        self.pos_embed = nn.Parameter(torch.zeros(1, g * g + 1, e))
        self.register_tokens = nn.Parameter(torch.zeros(1, r, e))
        self.mask_token = nn.Parameter(torch.zeros(1, e))
        self.patch_embed = PatchEmbed(e, c["patch"])
        self.blocks = nn.ModuleList([Block(e, c["mlp"]) for _ in range(c["depth"])])
        self.norm = nn.LayerNorm(e, eps=1e-6)

    def pos_for(self, hp, wp):
        if hp == self.grid and wp == self.grid:
            return self.pos_embed
        e = self.pos_embed.shape[-1]
        grid = self.pos_embed[:, 1:].reshape(1, self.grid, self.grid, e).permute(0, 3, 1, 2)
        grid = F.interpolate(grid.float(), size=(hp, wp), mode="bicubic", antialias=True)
        grid = grid.permute(0, 2, 3, 1).reshape(1, hp * wp, e)
        return torch.cat([self.pos_embed[:, :1], grid], dim=1)

    def forward(self, x):
        b, _, h, w = x.shape
        p = self.patch_embed.proj.kernel_size[0]
        hp, wp = h // p, w // p
        t = self.patch_embed.proj(x).flatten(2).transpose(1, 2)
        t = torch.cat([self.cls_token.expand(b, -1, -1), t], dim=1)
        t = t + self.pos_for(hp, wp)
        t = torch.cat([t[:, :1], self.register_tokens.expand(b, -1, -1), t[:, 1:]], dim=1)
        for blk in self.blocks:
            t = blk(t)
        t = self.norm(t)
        r = self.register_tokens.shape[1]
        return t[:, 1 + r:].reshape(b, hp, wp, -1).permute(0, 3, 1, 2)


class ImageEncoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.backbone_model = Backbone(c)
        self.feat_projection = nn.Conv2d(c["embed"], c["latent"], 1)


# --------------------------------------------------------------------------
# ResNet-18-style decoder


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


class UpsamplingAdd(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        self.upsample_layer = nn.Sequential(
            nn.Upsample(scale_factor=2, mode="bilinear", align_corners=False),
            nn.Conv2d(cin, cout, 1, bias=False),
            nn.InstanceNorm2d(cout),
        )

    def forward(self, x, skip):
        x = self.upsample_layer(x)
        if x.shape[-2:] != skip.shape[-2:]:
            x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
        return x + skip


class Decoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        l = c["latent"]
        c1, c2, c3 = c["widths"]
        self.first_conv = nn.Conv2d(l, c1, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(c1)
        self.layer1 = nn.Sequential(BasicBlock(c1, c1, 1), BasicBlock(c1, c1, 1))
        self.layer2 = nn.Sequential(BasicBlock(c1, c2, 2), BasicBlock(c2, c2, 1))
        self.layer3 = nn.Sequential(BasicBlock(c2, c3, 2), BasicBlock(c3, c3, 1))
        self.up3_skip = UpsamplingAdd(c3, c2)
        self.up2_skip = UpsamplingAdd(c2, c1)
        self.up1_skip = UpsamplingAdd(c1, l)
        self.segmentation_head = nn.Sequential(
            nn.Conv2d(l, l, 3, padding=1, bias=False), nn.InstanceNorm2d(l), nn.ReLU(inplace=True),
            nn.Identity(), nn.Conv2d(l, c["classes"], 1))

    def forward(self, x):
        skip1 = x
        x = F.relu(self.bn1(self.first_conv(x)))
        x = self.layer1(x)
        skip2 = x
        x = self.layer2(x)
        skip3 = x
        x = self.layer3(x)
        x = self.up3_skip(x, skip3)
        x = self.up2_skip(x, skip2)
        x = self.up1_skip(x, skip1)
        return self.segmentation_head(x)


# --------------------------------------------------------------------------
# The whole network


def scale_camera(cam, s):
    """cam = (w, h, fx, fy, cx, cy), pixel-centre convention."""
    w, h, fx, fy, cx, cy = cam
    return (w, h, fx * s, fy * s, (cx + 0.5) * s - 0.5, (cy + 0.5) * s - 0.5)


class Mapper(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        self.image_encoder = ImageEncoder(c)
        self.scale_classifier = nn.Linear(c["latent"], c["bins"])
        self.decoder = Decoder(c)

    def forward(self, image, cam):
        out = {}
        b, _, h, w = image.shape
        p = self.c["patch"]
        hp, wp = h // p, w // p
        x = F.interpolate(image, size=(hp * p, wp * p), mode="nearest")
        mean = torch.tensor(MEAN).view(1, 3, 1, 1)
        std = torch.tensor(STD).view(1, 3, 1, 1)
        x = (x - mean) / std
        out["network_input"] = x
        tokens = self.image_encoder.backbone_model(x)
        f = self.image_encoder.feat_projection(tokens)
        out["image_features"] = f
        scales = self.scale_classifier(f.moveaxis(1, -1))
        out["scale_logits"] = scales
        _, _, fx, fy, cx, cy = scale_camera(cam, wp / w)
        out["feature_camera"] = (fx, fy, cx, cy)
        fx, fy, cx = (torch.tensor(v, dtype=torch.float32) for v in (fx, fy, cx))

        # Polar projection: bin lerp via grid_sample (align_corners=True,
        # zeros outside), softmax over image rows, pooling.
        step = 1.0 / PPM
        depth = torch.arange(step, Z_MAX + step, step).flip(-1)
        nz = depth.numel()
        lg = (torch.log2(fy / depth) - SCALE_RANGE[0]) / (SCALE_RANGE[1] - SCALE_RANGE[0])
        grid = torch.stack([torch.zeros_like(lg), lg * 2 - 1], -1).view(1, nz, 1, 2).expand(b, -1, -1, -1)
        values = scales.reshape(b, hp * wp, -1, 1)
        score = F.grid_sample(values, grid, mode="bilinear", padding_mode="zeros", align_corners=True)
        score = score.reshape(b, hp, wp, nz)
        prob = score.softmax(dim=1)
        polar = torch.einsum("bchw,bhwz->bczw", f, prob)
        out["polar_features"] = polar

        # Cartesian projection: 2-D grid_sample on the polar map.
        nx = int(round(2 * X_MAX * PPM)) + 1
        xs = -X_MAX + step * torch.arange(nx, dtype=torch.float32)
        zs = Z_MAX - step * torch.arange(nz, dtype=torch.float32)
        zz, xx = torch.meshgrid(zs, xs, indexing="ij")
        u = fx * xx / (zz + 1e-8) + cx
        zi = (zz - step) / step
        g = torch.stack([u, zi], -1)
        g = (g + 0.5) / torch.tensor([float(wp), float(nz)]) * 2 - 1
        g = g * torch.tensor([1.0, -1.0])
        g = g[None].expand(b, -1, -1, -1)
        bev = F.grid_sample(polar, g, mode="bilinear", padding_mode="zeros", align_corners=False)
        ones = F.grid_sample(torch.ones_like(polar[:, :1]), g, mode="bilinear", padding_mode="zeros",
                             align_corners=False)
        out["bev_features"] = bev
        out["valid_bev"] = (ones[:, 0] > 1 - 1e-4)[..., :-1]
        logits = self.decoder(bev[..., :-1])
        out["logits"] = logits
        out["probabilities"] = torch.sigmoid(logits)
        return out


# --------------------------------------------------------------------------
# Preprocessing


def rotation(roll, pitch):
    r, p = math.radians(roll), math.radians(pitch)
    rz = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
    return rz @ rx


def preprocess(rgb, colmap_cam, roll, pitch, target):
    """rgb: (h, w, 3) uint8; colmap_cam: (fx, fy, cx, cy), COLMAP convention."""
    h, w, _ = rgb.shape
    fx, fy, cx, cy = colmap_cam
    cx, cy = cx - 0.5, cy - 0.5
    img = torch.from_numpy(np.array(rgb)).permute(2, 0, 1).float().div(255)
    # Gravity alignment: sample the input at K R K^-1 p.
    rmat = torch.from_numpy(rotation(roll, pitch))
    ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64),
                            indexing="ij")
    rays = torch.stack([(xs - cx) / fx, (ys - cy) / fy, torch.ones_like(xs)], -1)
    q = rays @ rmat.T
    sx = q[..., 0] / (q[..., 2] + 1e-8) * fx + cx
    sy = q[..., 1] / (q[..., 2] + 1e-8) * fy + cy
    grid = torch.stack([(sx + 0.5) / w * 2 - 1, (sy + 0.5) / h * 2 - 1], -1)[None]
    img = F.grid_sample(img[None].double(), grid, mode="bilinear", padding_mode="zeros",
                        align_corners=False)[0].float()
    valid = (sx >= -0.5) & (sx <= w - 0.5) & (sy >= -0.5) & (sy <= h - 0.5)
    # Long side to target (Python round = half to even), antialiased.
    s = target / max(h, w)
    nh, nw = int(round(h * s)), int(round(w * s))
    if (nh, nw) != (h, w):
        img = F.interpolate(img[None], size=(nh, nw), mode="bilinear", antialias=True,
                            align_corners=False)[0].clamp(0, 1)
        valid = F.interpolate(valid[None, None].float(), size=(nh, nw), mode="nearest")[0, 0] > 0.5
    cam = scale_camera((nw, nh, fx, fy, cx, cy), s)
    # Zero padding at the bottom/right.
    padded = torch.zeros(3, target, target)
    padded[:, :nh, :nw] = img
    pvalid = torch.zeros(target, target, dtype=torch.bool)
    pvalid[:nh, :nw] = valid
    return padded, pvalid, (target, target) + cam[2:]


# --------------------------------------------------------------------------
# Random weights


def randomize(model, gen):
    """Every weight, bias, norm parameter, running statistic and layer-scale
    is random and non-trivial; values are rounded to fp16 so the fp16
    safetensors and the mixed-dtype checkpoint hold exactly the same model."""
    for name, t in list(model.named_parameters()) + list(model.named_buffers()):
        if t.dtype != torch.float32:
            continue
        n = t.numel()
        if name.endswith("running_var"):
            v = torch.rand(t.shape, generator=gen) + 0.5
        elif name.endswith("running_mean"):
            v = torch.randn(t.shape, generator=gen) * 0.2
        elif name.endswith("gamma"):
            v = torch.rand(t.shape, generator=gen) * 0.8 + 0.2
        elif ("norm" in name or ".bn" in name or "downsample.1" in name) and name.endswith("weight"):
            v = 1 + 0.2 * torch.randn(t.shape, generator=gen)
        elif name.endswith("bias") or t.dim() < 2:
            v = 0.2 * torch.randn(t.shape, generator=gen)
        elif "token" in name or "pos_embed" in name:
            v = 0.5 * torch.randn(t.shape, generator=gen)
        else:
            fan_in = n // t.shape[0]
            v = torch.randn(t.shape, generator=gen) / math.sqrt(fan_in)
        if "scale_classifier.weight" in name:
            v = v * 4  # peaky depth distributions
        t.copy_(v.half().float())
    for name, t in model.named_buffers():
        if name.endswith("num_batches_tracked"):
            t.fill_(1234)


def lightning_checkpoint(state):
    """A state dict laid out like a Lightning .ckpt, with storages of mixed
    dtypes, a strided view, two tensors sharing one storage, int64 buffers
    and unimportable objects next to it."""
    sd = OrderedDict()
    for k, v in state.items():
        sd["model." + k] = v.half() if v.dtype == torch.float32 else v
    bb = "model.image_encoder.backbone_model."
    sd[bb + "cls_token"] = state["image_encoder.backbone_model.cls_token"].clone()  # FloatStorage
    w = state["image_encoder.backbone_model.blocks.0.attn.qkv.weight"]
    sd[bb + "blocks.0.attn.qkv.weight"] = w.t().contiguous().t()  # non-contiguous, f32
    assert not sd[bb + "blocks.0.attn.qkv.weight"].is_contiguous()
    nw, nb = state["image_encoder.backbone_model.norm.weight"], state["image_encoder.backbone_model.norm.bias"]
    shared = torch.cat([nw, nb])  # one storage, two views (offset 0 and E)
    sd[bb + "norm.weight"], sd[bb + "norm.bias"] = shared[: nw.numel()], shared[nw.numel():]
    g = state["image_encoder.backbone_model.blocks.0.ls1.gamma"]
    assert torch.equal(g.bfloat16().float(), g), "gamma must be bf16-exact"
    sd[bb + "blocks.0.ls1.gamma"] = g.bfloat16()
    # Like model.state_dict(): an OrderedDict carrying a `_metadata`
    # attribute, pickled as a BUILD on the dict.
    sd._metadata = OrderedDict((("model." + k) if k else "model", v) for k, v in state._metadata.items())
    hp = HParams(model=ConfigNode(name="mapper", latent_dim=16), lr=1e-3, note="not importable")
    opt = [{"state": {0: {"step": torch.tensor(7.0), "exp_avg": torch.zeros(3)}}, "param_groups": [{"lr": 1e-3}]}]
    return {"epoch": 3, "global_step": 99, "pytorch-lightning_version": "2.2.0", "state_dict": sd,
            "optimizer_states": opt, "hyper_parameters": hp}


def trained_checkpoint(model):
    """A Lightning checkpoint as training leaves it: the fp32 state_dict first,
    then Adam's state after one step (two fp32 moments and a step count per
    parameter, twice the weights' bytes), in Lightning's key order. The step is
    taken on a copy, so the state_dict holds exactly the golden weights."""
    import copy
    trained = copy.deepcopy(model).train()
    params = [p.requires_grad_(True) for p in trained.parameters()]
    opt = torch.optim.Adam(params, lr=1e-4)
    with torch.enable_grad():
        loss = sum((p.float() ** 2).sum() for p in params)
        loss.backward()
    opt.step()
    state = model.state_dict()
    sd = OrderedDict(("model." + k, v) for k, v in state.items())
    sd._metadata = OrderedDict((("model." + k) if k else "model", v) for k, v in state._metadata.items())
    return {"epoch": 11, "global_step": 36000, "pytorch-lightning_version": "2.2.0", "state_dict": sd,
            "loops": {"fit_loop": {"epoch_progress": {"total": {"ready": 12}}}},
            "callbacks": {"ModelCheckpoint{'monitor': 'loss/total/val'}": {"best_model_score": torch.tensor(0.25)}},
            "optimizer_states": [opt.state_dict()],
            "lr_schedulers": [{"last_epoch": 11, "base_lrs": [1e-4]}]}


def save_npy(out_dir, name, array):
    np.save(os.path.join(out_dir, name + ".npy"), np.ascontiguousarray(array))


def golden_model():
    """The reduced model with the golden weights (seeded)."""
    gen = torch.Generator().manual_seed(20240607)
    model = Mapper(SMALL).eval()
    randomize(model, gen)
    # bf16-exact layer scale for the checkpoint's BFloat16Storage.
    g = model.image_encoder.backbone_model.blocks[0].ls1.gamma
    g.copy_(g.bfloat16().float())
    return model


def generate(args):
    from PIL import Image
    from safetensors.torch import save_file

    os.makedirs(args.out, exist_ok=True)
    model = golden_model()
    state = model.state_dict()

    # fp16 halves the file and is exact: randomize() rounded every value.
    save_file({k: (v.half() if v.is_floating_point() else v).contiguous() for k, v in state.items()},
              os.path.join(args.out, "weights.safetensors"))
    torch.save(lightning_checkpoint(state), os.path.join(args.out, "weights.ckpt"))
    # As MIA's released checkpoint is laid out: weights, then optimizer state
    # (the ranged reader must fetch the first and skip the second).
    trained = trained_checkpoint(model)
    trained_path = os.path.join(args.out, "weights_trained.ckpt")
    torch.save(trained, trained_path)
    # What a ranged reader needs from that file, as torch and zipfile count it.
    import zipfile
    storages = lambda ts: sum({t.untyped_storage().data_ptr(): t.untyped_storage().nbytes() for t in ts}.values())
    moments = [t for st in trained["optimizer_states"][0]["state"].values() for t in st.values()
               if isinstance(t, torch.Tensor)]
    with zipfile.ZipFile(trained_path) as z:
        pkl = next(i for i in z.infolist() if i.filename.endswith("/data.pkl"))
        with open(os.path.join(args.out, "weights_trained.json"), "w") as f:
            json.dump({"file_bytes": os.path.getsize(trained_path),
                       "central_directory_offset": z.start_dir,
                       "data_pkl_bytes": pkl.file_size,
                       "state_dict_storage_bytes": storages(trained["state_dict"].values()),
                       "optimizer_storage_bytes": storages(moments)}, f, indent=1)

    # A tiny, partial checkpoint in pickle protocol 4 (FRAME, STACK_GLOBAL,
    # MEMOIZE, SHORT_BINUNICODE): the loader must parse it and then list
    # what is missing or misshapen.
    partial = {"state_dict": OrderedDict([
        ("model.scale_classifier.weight", state["scale_classifier.weight"]),
        ("model.scale_classifier.bias", state["scale_classifier.bias"].double()),
    ])}
    torch.save(partial, os.path.join(args.out, "partial_protocol4.pt"), pickle_protocol=4)

    photo = Image.open(args.image).convert("RGB")
    small = photo.resize((args.width, args.height), Image.BICUBIC)
    rgb = np.asarray(small, dtype=np.uint8)
    focal = args.focal_ratio * max(args.width, args.height)
    colmap = (focal, focal, args.width / 2, args.height / 2)
    image, valid, cam = preprocess(rgb, colmap, args.roll, args.pitch, args.target)
    out = model(image[None], cam)

    save_npy(args.out, "input_rgb", rgb)
    save_npy(args.out, "preprocessed", image.numpy().astype(np.float32))
    save_npy(args.out, "preprocessed_valid", valid.numpy().astype(np.uint8))
    save_npy(args.out, "image_features", out["image_features"][0].numpy())
    save_npy(args.out, "scale_logits", out["scale_logits"][0].numpy())
    save_npy(args.out, "polar_features", out["polar_features"][0].numpy())
    # The full BEV is 100×101×latent; four channels keep the goldens small.
    save_npy(args.out, "bev_features_c0_4", out["bev_features"][0, :4].numpy())
    save_npy(args.out, "logits", out["logits"][0].numpy())
    save_npy(args.out, "probabilities", out["probabilities"][0].numpy())
    save_npy(args.out, "valid_bev", out["valid_bev"][0].numpy().astype(np.uint8))
    meta = dict(
        source_image=os.path.basename(args.image), width=args.width, height=args.height,
        fx=colmap[0], fy=colmap[1], cx=colmap[2], cy=colmap[3], roll=args.roll, pitch=args.pitch,
        target_size=args.target, preprocessed_camera=list(cam), feature_camera=list(out["feature_camera"]),
        torch=torch.__version__, config=SMALL,
    )
    with open(os.path.join(args.out, "meta.json"), "w") as f:
        json.dump(meta, f, indent=1)
    total = sum(os.path.getsize(os.path.join(args.out, n)) for n in os.listdir(args.out))
    print(f"wrote {len(os.listdir(args.out))} files, {total / 1e6:.2f} MB, to {args.out}")


# The three tensors of the confidence head an older MIA decoder had; MIA's
# released checkpoint still holds them (shapes: a 3x3 conv latent->latent
# without bias, then a 1x1 conv latent->1).
LEGACY = ("decoder.confidence_head.0.weight", "decoder.confidence_head.3.weight",
          "decoder.confidence_head.3.bias")


def mia_hyper_parameters(c, **override):
    """Lightning's `save_hyperparameters(cfg)` of a Hydra config: an OmegaConf
    DictConfig with MIA's `model` and `data` settings (the values of
    mapper.yaml and mia.yaml, widths of the reduced model), an interpolation
    and settings mapit does not read."""
    from omegaconf import OmegaConf
    cfg = {
        "model": {"name": "map_perception_net", "num_classes": c["classes"], "latent_dim": c["latent"],
                  "z_max": 50, "x_max": 25, "z_min": None, "pixel_per_meter": 2,
                  "num_scale_bins": c["bins"], "scale_range": [0, 9],
                  "image_encoder": {"name": "feature_extractor_DPT",
                                    "backbone": {"output_dim": "${model.latent_dim}", "frozen": True}}},
        "data": {"name": "mapillary", "resize_image": 512, "pad_to_square": True, "rectify_pitch": True,
                 "gravity_align": True, "pixel_per_meter": "${model.pixel_per_meter}",
                 "target_focal_length": None, "reduce_fov": None},
        "training": {"lr": 1e-4, "num_epochs": 15, "precision": "bf16-mixed"},
    }
    for path, value in override.items():
        group, key = path.split("__")
        cfg[group][key] = value
    return OmegaConf.create(cfg)


def legacy_state(model, misshapen=None):
    """The golden weights as a fp32 state_dict with MIA's three legacy tensors
    inserted after the decoder's (seeded, non-trivial values); `misshapen`
    names a tensor stored with one row too few."""
    state = model.state_dict()
    latent = SMALL["latent"]
    gen = torch.Generator().manual_seed(18)
    legacy = OrderedDict([
        ("model." + LEGACY[0], torch.randn(latent, latent, 3, 3, generator=gen)),
        ("model." + LEGACY[1], torch.randn(1, latent, 1, 1, generator=gen)),
        ("model." + LEGACY[2], torch.randn(1, generator=gen)),
    ])
    sd = OrderedDict()
    for k, v in state.items():
        sd["model." + k] = v[:-1].clone() if k == misshapen else v
    last_decoder = [k for k in sd if k.startswith("model.decoder.")][-1]
    items = list(sd.items())
    at = [k for k, _ in items].index(last_decoder) + 1
    sd = OrderedDict(items[:at] + list(legacy.items()) + items[at:])
    sd._metadata = OrderedDict((("model." + k) if k else "model", v) for k, v in state._metadata.items())
    return sd


def legacy_budget(path, out):
    """What a ranged reader that skips the legacy head transfers from `path`,
    as Python's zipfile and pickle see the archive: the end of the file from
    the central directory on, and the extent (local header to the next entry)
    of data.pkl and of each storage the other state_dict tensors use."""
    import pickle
    import zipfile

    class Keys(pickle.Unpickler):
        """Unpickles a state_dict with each tensor replaced by its storage key."""
        def persistent_load(self, pid):
            return pid[2]

        def find_class(self, module, name):
            if module == "torch._utils" and name == "_rebuild_tensor_v2":
                return lambda key, *rest: ("storage", key)
            if module.startswith("torch"):
                return lambda *a, **k: None
            return super().find_class(module, name)

    with zipfile.ZipFile(path) as z:
        infos = sorted(z.infolist(), key=lambda i: i.header_offset)
        ends = [i.header_offset for i in infos[1:]] + [z.start_dir]
        span = {i.filename: end - i.header_offset for i, end in zip(infos, ends)}
        pkl = next(n for n in span if n.endswith("/data.pkl"))
        prefix = pkl[: -len("data.pkl")]
        sd = Keys(z.open(pkl)).load()["state_dict"]
    used = {v[1] for k, v in sd.items() if k[len("model."):] not in LEGACY}
    legacy_keys = {sd["model." + k][1] for k in LEGACY}
    assert not used & legacy_keys
    size = os.path.getsize(path)
    with open(out, "w") as f:
        json.dump({"file_bytes": size,
                   "ranged_bytes": size - z.start_dir + span[pkl] + sum(span[prefix + "data/" + k] for k in used),
                   "legacy_entry_bytes": sum(span[prefix + "data/" + k] for k in legacy_keys)}, f, indent=1)


def legacy(args):
    """Writes the checkpoints of MIA's layout with the legacy confidence head
    (the golden files `golden` writes are left alone)."""
    import copy
    os.makedirs(args.out, exist_ok=True)
    model = golden_model()
    # The same weights as weights_trained.ckpt, or the comparison is moot.
    trained = torch.load(os.path.join(args.out, "weights_trained.ckpt"), map_location="cpu", weights_only=False)
    for k, v in model.state_dict().items():
        assert torch.equal(trained["state_dict"]["model." + k], v), k
    sd = legacy_state(model)
    # As training leaves it, the optimizer's state after the weights: here a
    # fine-tune of the decoder only (one Adam step on a copy), which keeps
    # the file small.
    tuned = copy.deepcopy(model).train()
    params = [p.requires_grad_(True) for p in tuned.decoder.parameters()]
    opt = torch.optim.Adam(params, lr=1e-4)
    with torch.enable_grad():
        sum((p ** 2).sum() for p in params).backward()
    opt.step()
    ckpt = {"epoch": 14, "global_step": 42000, "pytorch-lightning_version": "2.2.0", "state_dict": sd,
            "loops": {"fit_loop": {"epoch_progress": {"total": {"ready": 15}}}},
            "callbacks": {"ModelCheckpoint{'monitor': 'loss/total/val'}": {"best_model_score": torch.tensor(0.5)}},
            "optimizer_states": [opt.state_dict()],
            "lr_schedulers": [{"last_epoch": 14, "base_lrs": [1e-4]}],
            "hyper_parameters": mia_hyper_parameters(SMALL)}
    torch.save(ckpt, os.path.join(args.out, "weights_legacy.ckpt"))
    # The same with one required tensor a row short: still an error.
    torch.save({"state_dict": legacy_state(model, misshapen="decoder.segmentation_head.4.bias"),
                "hyper_parameters": mia_hyper_parameters(SMALL)},
               os.path.join(args.out, "weights_legacy_misshapen.ckpt"))
    # Hyper-parameters that disagree with the architecture (latent_dim) and
    # with the preprocessing (resize_image, gravity_align); only the tensors
    # that fix latent_dim and the scale bins.
    state = model.state_dict()
    kept = ("image_encoder.feat_projection.weight", "image_encoder.feat_projection.bias",
            "scale_classifier.weight", "scale_classifier.bias")
    tiny = {"state_dict": OrderedDict((("model." + k), state[k]) for k in kept),
            "hyper_parameters": mia_hyper_parameters(SMALL, model__latent_dim=64, data__resize_image=384,
                                                     data__gravity_align=False)}
    torch.save(tiny, os.path.join(args.out, "hparams_mismatch.pt"))
    legacy_budget(os.path.join(args.out, "weights_legacy.ckpt"), os.path.join(args.out, "weights_legacy.json"))
    for name in ("weights_legacy.ckpt", "weights_legacy_misshapen.ckpt", "hparams_mismatch.pt"):
        print(f"{name}: {os.path.getsize(os.path.join(args.out, name)) / 1e6:.2f} MB")


def bench(args):
    torch.set_num_threads(args.threads)
    model = Mapper(VIT_B).eval()
    randomize(model, torch.Generator().manual_seed(0))
    image = torch.rand(1, 3, 512, 512)
    cam = (512, 512, 400.0, 400.0, 255.5, 255.5)
    model(image, cam)  # warm-up
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        model(image, cam)
        times.append(time.perf_counter() - t0)
    print(f"torch {torch.__version__}, {args.threads} threads, ViT-B 512x512: "
          f"min {min(times):.3f} s, mean {sum(times) / len(times):.3f} s over {args.runs} runs")


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(os.path.dirname(here))
    ap = argparse.ArgumentParser(description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("golden", help="write reduced-model weights and golden tensors")
    g.add_argument("--image", default=os.path.join(root, "tests", "fixtures", "images", "lund", "01.jpg"))
    g.add_argument("--out", default=os.path.join(root, "crates", "mapper", "tests", "golden"))
    g.add_argument("--width", type=int, default=224)
    g.add_argument("--height", type=int, default=168)
    g.add_argument("--focal-ratio", type=float, default=35.0 / 36.0)
    g.add_argument("--roll", type=float, default=3.0)
    g.add_argument("--pitch", type=float, default=-4.0)
    g.add_argument("--target", type=int, default=160)
    lg = sub.add_parser("legacy", help="write checkpoints with MIA's legacy confidence head "
                        "and hyper_parameters (needs omegaconf)")
    lg.add_argument("--out", default=os.path.join(root, "crates", "mapper", "tests", "golden"))
    b = sub.add_parser("bench", help="time the full-size ViT-B model at 512x512")
    b.add_argument("--threads", type=int, default=torch.get_num_threads())
    b.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    {"golden": generate, "legacy": legacy, "bench": bench}[args.cmd](args)


if __name__ == "__main__":
    main()
