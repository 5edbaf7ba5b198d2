"""Losses: the paper's Eq. 1 per-pixel binary logistic detector loss, SuperPoint's cell
cross-entropy (ablation), SuperPoint's descriptor hinge loss on homography-warped pairs."""
import torch
import torch.nn.functional as F


def pixel_log_probs(logits):
    """log C and log(1 - C) per pixel, C = depth-to-space of softmax(logits)[:64]."""
    lp = F.log_softmax(logits, dim=1)[:, :64]
    logc = F.pixel_shuffle(lp, 8)[:, 0]
    log1mc = torch.log1p(-torch.exp(logc).clamp(max=1 - 1e-6))
    return logc, log1mc


def detector_loss_logistic(logits, labels, pos_weight=1.0, mask=None):
    """Eq. 1: (1/HW) sum -L log C - (1 - L) log(1 - C). labels: N x H x W in {0, 1}.
    pos_weight (1 = the paper) optionally up-weights the rare positives."""
    logc, log1mc = pixel_log_probs(logits)
    l = -(pos_weight * labels * logc + (1 - labels) * log1mc)
    if mask is not None:
        return (l * mask).sum() / mask.sum().clamp(min=1)
    return l.mean()


def labels_to_cells(labels, generator=None):
    """SuperPoint's cell targets: one label per 8x8 cell, a random labelled pixel of the cell
    when there are several, 64 (dustbin) when none."""
    N, H, W = labels.shape
    cells = F.pixel_unshuffle(labels[:, None], 8)  # N x 64 x Hc x Wc
    noise = torch.rand(cells.shape, generator=generator) * 0.5
    score = torch.cat([cells * 2 + noise * cells, torch.ones_like(cells[:, :1])], 1)
    return score.argmax(1)


def detector_loss_cell_ce(logits, labels):
    return F.cross_entropy(logits, labels_to_cells(labels))


def descriptor_loss(desc_a, desc_b, H_ab, valid_b=None, pos_margin=1.0, neg_margin=0.2,
                    lambda_d=250.0, cell=8):
    """SuperPoint hinge loss. desc_*: N x D x Hc x Wc (L2-normalized); H_ab: N x 3 x 3 maps
    pixel coordinates of A into B. A cell pair (a, b) is a positive when the warped centre of a
    lies within `cell` pixels of the centre of b."""
    N, D, Hc, Wc = desc_a.shape
    dev = desc_a.device
    ys, xs = torch.meshgrid(torch.arange(Hc, device=dev), torch.arange(Wc, device=dev), indexing="ij")
    centers = torch.stack([xs, ys], -1).reshape(-1, 2).float() * cell + cell / 2 - 0.5  # P x 2
    P = centers.shape[0]
    hom = torch.cat([centers, torch.ones(P, 1, device=dev)], 1)  # P x 3
    warped = torch.einsum("nij,pj->npi", H_ab, hom)
    warped = warped[..., :2] / warped[..., 2:3].clamp(min=1e-6)
    dist = torch.cdist(warped, centers[None].expand(N, -1, -1))  # N x P(a) x P(b)
    s = (dist <= cell).float()
    da = desc_a.reshape(N, D, P)
    db = desc_b.reshape(N, D, P)
    dot = torch.einsum("ndp,ndq->npq", da, db)
    l = lambda_d * s * F.relu(pos_margin - dot) + (1 - s) * F.relu(dot - neg_margin)
    return l.mean()
