//! The training kernel: the cost ½·mean‖y − t‖² of a network over a batch of samples and its
//! gradient, forward and backward in one pass over the samples.
//!
//! Samples go in chunks of [`LANES`]; inside a chunk every value is a lane array (one per
//! sample), so each step of the network is a loop over lanes that the compiler turns into
//! vector instructions. A chunk's activations, deltas and the gradient's lane accumulators are
//! small and reused across chunks and across evaluations ([`Workspace`]): an evaluation
//! allocates nothing. A difference network N(x) − N(x₀) shares its two passes where they agree:
//! the baseline's first layer is the main one less the difference inputs' columns, the output
//! layer's bias cancels, and the first layer's gradient of the two passes is taken at once.
//!
//! The order of every sum is fixed by this code (lanes, then chunks, then the lanes summed
//! in order), not by the vector width, and every multiply-add is fused (rounded once): the
//! result is the same bit for bit with or without the wider instructions, on any x86-64. The
//! wider ones (AVX2 with FMA, AVX-512) are chosen at run time when the CPU has them; the
//! baseline fuses through the C library's `fma`, which is exact everywhere but slow where the
//! CPU has no FMA unit.

use std::sync::mpsc;

use nalgebra::DMatrix;

use crate::mlp::{param_count, tanh, Mlp};

impl Mlp {
    /// Cost ½·mean‖y − t‖² over normalised samples, and its gradient in `params`. Training
    /// keeps its [`Batch`] and [`Workspace`] and calls [`cost_and_gradient`] instead.
    pub fn cost_and_gradient(
        &self,
        params: &[f64],
        x: &DMatrix<f64>,
        t: &DMatrix<f64>,
    ) -> (f64, Vec<f64>) {
        let mut grad = vec![0.0; params.len()];
        let cost = cost_and_gradient(
            self,
            params,
            &Batch::new(x, t),
            &mut Workspace::default(),
            &mut grad,
        );
        (cost, grad)
    }
}

/// Samples per chunk.
pub const LANES: usize = 8;
/// Chunks whose share of the gradient is summed in registers before it joins the
/// accumulators.
const BLOCK: usize = 4;
type Lane = [f64; LANES];
const ZERO: Lane = [0.0; LANES];

/// Normalised samples laid out for the kernel: chunk by chunk, each input (and target) a lane
/// array. The last chunk is padded with samples that count for nothing.
#[derive(Debug, Clone)]
pub struct Batch {
    samples: usize,
    inputs: usize,
    outputs: usize,
    x: Vec<Lane>,
    t: Vec<Lane>,
    /// 1 for the real samples of the last chunk, 0 for its padding.
    last_mask: Lane,
}

impl Batch {
    /// From normalised inputs (inputs × samples) and targets (outputs × samples).
    ///
    /// # Panics
    /// When `x` and `t` hold different numbers of samples.
    pub fn new(x: &DMatrix<f64>, t: &DMatrix<f64>) -> Self {
        assert_eq!(x.ncols(), t.ncols(), "as many targets as inputs");
        let (n, ni, no) = (x.ncols(), x.nrows(), t.nrows());
        let chunks = n.div_ceil(LANES);
        let mut bx = vec![ZERO; chunks * ni];
        let mut bt = vec![ZERO; chunks * no];
        for s in 0..n {
            let (c, l) = (s / LANES, s % LANES);
            for i in 0..ni {
                bx[c * ni + i][l] = x[(i, s)];
            }
            for k in 0..no {
                bt[c * no + k][l] = t[(k, s)];
            }
        }
        let mut last_mask = ZERO;
        let real = n - chunks.saturating_sub(1) * LANES;
        last_mask[..real].fill(1.0);
        Self {
            samples: n,
            inputs: ni,
            outputs: no,
            x: bx,
            t: bt,
            last_mask,
        }
    }

    pub fn samples(&self) -> usize {
        self.samples
    }

    fn chunks(&self) -> usize {
        self.samples.div_ceil(LANES)
    }

    /// Where the second half of the chunks starts, and how many there are.
    fn halves(&self) -> (usize, usize) {
        let chunks = self.chunks();
        (chunks.div_ceil(2), chunks)
    }

    /// Whether handing half of an evaluation to another thread pays: with fewer samples the
    /// hand-over costs more than the half.
    pub fn worth_splitting(&self) -> bool {
        self.samples >= MIN_SPLIT
    }
}

/// Samples below which an evaluation stays on one thread.
const MIN_SPLIT: usize = 512;

/// The kernel's buffers, kept between evaluations.
#[derive(Debug, Default, Clone)]
pub struct Workspace {
    /// Where each layer's weights start in the params.
    param_off: Vec<usize>,
    /// Each layer's outputs for the block's chunks (hidden activations, then the network's
    /// output), and the same for a difference network's baseline pass.
    acts: Vec<Vec<Lane>>,
    base: Vec<Vec<Lane>>,
    /// For each chunk of the block, x − x₀ (read in the difference inputs only).
    shift: Vec<Lane>,
    /// Each input's baseline value: `Some(c)` for a difference input (x₀ = c), else `None`.
    baseline: Vec<Option<f64>>,
    /// Per layer, for each chunk of the block: its input (for a difference network's output
    /// layer, main less baseline), its baseline input, and the deltas of its outputs in the
    /// main and the baseline pass.
    block_in: Vec<Vec<Lane>>,
    block_in0: Vec<Vec<Lane>>,
    block_delta: Vec<Vec<Lane>>,
    block_delta0: Vec<Vec<Lane>>,
    /// The gradient's and the cost's lane accumulators.
    grad: Vec<Lane>,
    cost: Lane,
    /// The buffers of the batch's second half, when this thread evaluates it too.
    other: Option<Box<Workspace>>,
    /// A second half's gradient, each parameter's lanes summed ([`second_half`]).
    sums: Vec<f64>,
}

impl Workspace {
    fn prepare(&mut self, net: &Mlp) {
        let s = &net.sizes;
        let layers = s.len() - 1;
        let sized = |v: &mut Vec<Vec<Lane>>, len: &dyn Fn(usize) -> usize| {
            v.resize_with(layers, Vec::new);
            for (l, b) in v.iter_mut().enumerate() {
                b.resize(len(l), ZERO);
            }
        };
        sized(&mut self.acts, &|l| BLOCK * s[l + 1]);
        sized(&mut self.base, &|l| BLOCK * s[l + 1]);
        sized(&mut self.block_in, &|l| BLOCK * s[l]);
        sized(&mut self.block_in0, &|l| BLOCK * s[l]);
        sized(&mut self.block_delta, &|l| BLOCK * s[l + 1]);
        sized(&mut self.block_delta0, &|l| BLOCK * s[l + 1]);
        self.param_off.clear();
        let mut p = 0;
        for l in 0..layers {
            self.param_off.push(p);
            p += s[l] * s[l + 1] + s[l + 1];
        }
        self.shift.resize(BLOCK * s[0], ZERO);
        self.grad.clear();
        self.grad.resize(param_count(s), ZERO);
        self.baseline.clear();
        self.baseline.resize(s[0], None);
        for &r in &net.difference_inputs {
            self.baseline[r] = Some(-net.input_mean[r] / net.input_scale[r]);
        }
        self.cost = ZERO;
    }
}

/// The instruction sets the kernel is built for; each gives the same result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// What every x86-64 (or other target) has.
    Baseline,
    Avx2,
    Avx512,
}

impl Isa {
    /// The widest this CPU has.
    pub fn best() -> Self {
        static BEST: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *BEST.get_or_init(|| Self::available().last().copied().unwrap_or(Self::Baseline))
    }

    /// Those this CPU has, narrowest first.
    pub fn available() -> Vec<Self> {
        let mut v = vec![Self::Baseline];
        #[cfg(target_arch = "x86_64")]
        {
            if avx2_fma() {
                v.push(Self::Avx2);
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                v.push(Self::Avx512);
            }
        }
        v
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Baseline => "baseline",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
        }
    }
}

/// Cost ½·mean‖y − t‖² of `net` with weights `params` over `batch`; writes the gradient into
/// `grad`. Uses the widest instruction set the CPU has, on this thread.
///
/// # Panics
/// When the batch, the params or `grad` do not fit the network's shape.
pub fn cost_and_gradient(
    net: &Mlp,
    params: &[f64],
    batch: &Batch,
    ws: &mut Workspace,
    grad: &mut [f64],
) -> f64 {
    cost_and_gradient_with(Isa::best(), net, params, batch, ws, grad, None)
}

/// [`cost_and_gradient`] on the given instruction set (one this CPU lacks falls back to the
/// baseline), the batch's second half on `helper`'s thread if there is one (and the batch is
/// large enough to pay for the hand-over).
///
/// The batch is summed as two halves either way, each in its own accumulators, and the
/// halves added in order: one thread or two give the same bits.
pub fn cost_and_gradient_with(
    isa: Isa,
    net: &Mlp,
    params: &[f64],
    batch: &Batch,
    ws: &mut Workspace,
    grad: &mut [f64],
    helper: Option<&mut Helper>,
) -> f64 {
    assert_eq!(batch.inputs, net.inputs(), "batch inputs");
    assert_eq!(batch.outputs, net.outputs(), "batch outputs");
    assert_eq!(params.len(), param_count(&net.sizes), "params");
    assert_eq!(grad.len(), params.len(), "gradient");
    let (half, chunks) = batch.halves();
    ws.prepare(net);
    let handed = match helper {
        Some(h) if batch.worth_splitting() && h.serves(net, batch) => h.start(params),
        _ => None,
    };
    dispatch(isa, net, params, batch, ws, 0, half);
    let mut other = ws.other.take().unwrap_or_default();
    let (cost1, g1) = match handed.and_then(Handed::finish) {
        Some(done) => done,
        None => (
            second_half(isa, net, params, batch, &mut other, half, chunks),
            &other.sums[..],
        ),
    };
    for ((g, a), b) in grad.iter_mut().zip(&ws.grad).zip(g1) {
        *g = sum(a) + b;
    }
    let cost = 0.5 * (sum(&ws.cost) + cost1) / batch.samples.max(1) as f64;
    ws.other = Some(other);
    cost
}

/// The chunks from `lo` to `hi` into `ws`, as the second half of an evaluation: each
/// parameter's lanes summed into `ws.sums`; returns the lanes' sum of squares. The helper
/// thread and the caller's thread evaluate a second half by this one function.
fn second_half(
    isa: Isa,
    net: &Mlp,
    params: &[f64],
    batch: &Batch,
    ws: &mut Workspace,
    lo: usize,
    hi: usize,
) -> f64 {
    ws.prepare(net);
    dispatch(isa, net, params, batch, ws, lo, hi);
    ws.sums.clear();
    ws.sums.extend(ws.grad.iter().map(sum));
    sum(&ws.cost)
}

/// The cores this process may run on (read once).
pub fn cores() -> usize {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// A second thread that evaluates the second half of one batch for one network (see
/// [`with_helper`]).
#[derive(Debug)]
pub struct Helper {
    to: mpsc::Sender<Job>,
    from: mpsc::Receiver<Job>,
    /// The job's buffers while no evaluation is under way.
    job: Option<Job>,
    /// The addresses of the network and batch the thread evaluates: another pair is
    /// evaluated on the caller's thread.
    serves: (usize, usize),
}

/// One evaluation's hand-over: the weights, and back the second half's gradient (each
/// parameter's lanes summed) and cost (the lanes' sum of squares).
#[derive(Debug)]
struct Job {
    params: Vec<f64>,
    grad: Vec<f64>,
    cost: f64,
}

/// The hand-over of one evaluation to the helper, until its half comes back.
#[derive(Debug)]
struct Handed<'h>(&'h mut Helper);

impl Helper {
    fn serves(&self, net: &Mlp, batch: &Batch) -> bool {
        self.serves
            == (
                std::ptr::from_ref(net) as usize,
                std::ptr::from_ref(batch) as usize,
            )
    }

    /// Hands the second half of an evaluation at `params` to the thread; `None` if the thread
    /// is gone (the caller evaluates both halves itself).
    fn start(&mut self, params: &[f64]) -> Option<Handed<'_>> {
        let mut job = self.job.take()?;
        job.params.clear();
        job.params.extend_from_slice(params);
        self.to.send(job).ok()?;
        Some(Handed(self))
    }
}

impl<'h> Handed<'h> {
    /// The second half's cost and gradient, once the thread has them.
    fn finish(self) -> Option<(f64, &'h [f64])> {
        let helper = self.0;
        let job = helper.from.recv().ok()?;
        let job = helper.job.insert(job);
        Some((job.cost, &job.grad))
    }
}

/// Runs `f` with a [`Helper`]: a thread, alive for the call, that evaluates the second half of
/// `batch` for `net`'s shape (with whatever weights each evaluation brings) on `isa`.
pub fn with_helper<R>(isa: Isa, net: &Mlp, batch: &Batch, f: impl FnOnce(&mut Helper) -> R) -> R {
    let (to, jobs) = mpsc::channel::<Job>();
    let (done, from) = mpsc::channel::<Job>();
    std::thread::scope(|sc| {
        sc.spawn(move || {
            let (half, chunks) = batch.halves();
            let mut ws = Workspace::default();
            for mut job in jobs {
                job.cost = second_half(isa, net, &job.params, batch, &mut ws, half, chunks);
                std::mem::swap(&mut job.grad, &mut ws.sums);
                if done.send(job).is_err() {
                    break;
                }
            }
        });
        let mut helper = Helper {
            to,
            from,
            job: Some(Job {
                params: Vec::new(),
                grad: Vec::new(),
                cost: 0.0,
            }),
            serves: (
                std::ptr::from_ref(net) as usize,
                std::ptr::from_ref(batch) as usize,
            ),
        };
        // Dropping the helper closes its channel, and the thread ends with the scope.
        f(&mut helper)
    })
}

fn dispatch(
    isa: Isa,
    net: &Mlp,
    params: &[f64],
    batch: &Batch,
    ws: &mut Workspace,
    lo: usize,
    hi: usize,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if isa == Isa::Avx512 && std::arch::is_x86_feature_detected!("avx512f") {
            #[allow(unsafe_code)]
            // SAFETY: the CPU has AVX-512F, checked just above.
            return unsafe { run_avx512(net, params, batch, ws, lo, hi) };
        }
        if isa == Isa::Avx2 && avx2_fma() {
            #[allow(unsafe_code)]
            // SAFETY: the CPU has AVX2 and FMA, checked just above.
            return unsafe { run_avx2(net, params, batch, ws, lo, hi) };
        }
    }
    run(net, params, batch, ws, lo, hi)
}

#[cfg(target_arch = "x86_64")]
fn avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_avx512(net: &Mlp, params: &[f64], b: &Batch, ws: &mut Workspace, lo: usize, hi: usize) {
    run(net, params, b, ws, lo, hi)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2(net: &Mlp, params: &[f64], b: &Batch, ws: &mut Workspace, lo: usize, hi: usize) {
    run(net, params, b, ws, lo, hi)
}

/// The whole evaluation, for the instruction set of the caller.
#[inline(always)]
fn run(net: &Mlp, params: &[f64], b: &Batch, ws: &mut Workspace, lo: usize, hi: usize) {
    let inv_n = 1.0 / b.samples.max(1) as f64;
    let all = [1.0; LANES];
    let chunks = b.chunks();
    let mask = |c: usize| if c + 1 == chunks { b.last_mask } else { all };
    let mut first = lo;
    while first < hi {
        let count = (hi - first).min(BLOCK);
        if count == BLOCK {
            let masks = std::array::from_fn(|k| mask(first + k));
            pass::<BLOCK>(net, params, b, first, 0, &masks, inv_n, ws);
        } else {
            for j in 0..count {
                pass::<1>(net, params, b, first + j, j, &[mask(first + j)], inv_n, ws);
            }
        }
        accumulate(net, ws, count);
        first += count;
    }
}

#[inline(always)]
fn sum(l: &Lane) -> f64 {
    l.iter().sum()
}

/// Chunks `c..c + N` forward and backward, as the block's chunks `j..j + N`: their inputs
/// and deltas go to the block's buffers, their cost to the cost's accumulator.
///
/// The N chunks go through each step side by side, so that each weight is loaded once for
/// all of them and the CPU has N independent sums to overlap; each sample still meets the
/// same operations in the same order as on its own.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pass<const N: usize>(
    net: &Mlp,
    params: &[f64],
    b: &Batch,
    c: usize,
    j: usize,
    masks: &[Lane; N],
    inv_n: f64,
    ws: &mut Workspace,
) {
    let s = &net.sizes;
    let layers = s.len() - 1;
    let top = layers - 1;
    let diff = !net.difference_inputs.is_empty();
    let ni = s[0];
    let x: [&[Lane]; N] = std::array::from_fn(|k| &b.x[(c + k) * ni..(c + k + 1) * ni]);
    if diff {
        // x − x₀, which is zero but in the difference inputs (where x₀ is their baseline).
        for (k, xk) in x.iter().enumerate() {
            for &d in &net.difference_inputs {
                let base = ws.baseline[d].unwrap_or(0.0);
                ws.shift[(j + k) * ni + d] = sub(xk[d], [base; LANES]);
            }
        }
    }

    // Forward.
    for l in 0..layers {
        let (i_n, o_n) = (s[l], s[l + 1]);
        let (w, bias) = layer(params, ws.param_off[l], i_n, o_n);
        let (done, rest) = ws.acts.split_at_mut(l);
        let (done0, rest0) = ws.base.split_at_mut(l);
        let out = &mut rest[0][j * o_n..(j + N) * o_n];
        let out0 = &mut rest0[0][j * o_n..(j + N) * o_n];
        fn of(v: &[Vec<Lane>], l: usize, at: usize, i_n: usize) -> &[Lane] {
            &v[l - 1][at * i_n..(at + 1) * i_n]
        }
        let input: [&[Lane]; N] = std::array::from_fn(|k| {
            if l == 0 {
                x[k]
            } else {
                of(done, l, j + k, i_n)
            }
        });
        let input0: [&[Lane]; N] = std::array::from_fn(|k| {
            if l == 0 {
                x[k]
            } else {
                of(done0, l, j + k, i_n)
            }
        });
        let slot = j * i_n..(j + N) * i_n;
        if diff && l == top {
            // y = W (a − a₀): the output bias cancels.
            let u = &mut ws.block_in[l][slot];
            for (k, (a, a0)) in input.iter().zip(&input0).enumerate() {
                for (i, ((u, a), a0)) in u[k * i_n..(k + 1) * i_n]
                    .iter_mut()
                    .zip(*a)
                    .zip(*a0)
                    .enumerate()
                {
                    // A one-layer network's input: x₀ is x but in the difference inputs.
                    let a0 = match (l, ws.baseline.get(i)) {
                        (0, Some(Some(v))) => [*v; LANES],
                        _ => *a0,
                    };
                    *u = sub(*a, a0);
                }
            }
            let u: &[Lane] = u;
            let u: [&[Lane]; N] = std::array::from_fn(|k| &u[k * i_n..(k + 1) * i_n]);
            dense(w, None, &u, out, false);
            continue;
        }
        for (k, input) in input.iter().enumerate() {
            ws.block_in[l][(j + k) * i_n..(j + k + 1) * i_n].copy_from_slice(input);
        }
        if diff && l == 0 {
            // x₀ differs from x in the difference inputs only.
            for o in 0..o_n {
                let row = &w[o * i_n..(o + 1) * i_n];
                let mut acc = [[bias[o]; LANES]; N];
                for (i, wv) in row.iter().enumerate() {
                    for (acc, x) in acc.iter_mut().zip(&x) {
                        *acc = madd(*acc, [*wv; LANES], x[i]);
                    }
                }
                for (k, acc) in acc.iter().enumerate() {
                    let mut acc0 = *acc;
                    for &d in &net.difference_inputs {
                        acc0 = sub(acc0, scale(row[d], ws.shift[(j + k) * ni + d]));
                    }
                    out[k * o_n + o] = tanh_lane(*acc);
                    out0[k * o_n + o] = tanh_lane(acc0);
                }
            }
            continue;
        }
        let hidden = l < top;
        dense(w, Some(bias), &input, out, hidden);
        if diff {
            for (k, input0) in input0.iter().enumerate() {
                ws.block_in0[l][(j + k) * i_n..(j + k + 1) * i_n].copy_from_slice(input0);
            }
            dense(w, Some(bias), &input0, out0, hidden);
        }
    }

    // Output deltas and cost.
    let o_n = s[layers];
    for (k, mask) in masks.iter().enumerate() {
        let t = &b.t[(c + k) * b.outputs..(c + k + 1) * b.outputs];
        let here = (j + k) * o_n..(j + k + 1) * o_n;
        let delta = &mut ws.block_delta[top][here.clone()];
        for ((d, y), t) in delta.iter_mut().zip(&ws.acts[top][here]).zip(t) {
            let e = mul(sub(*y, *t), *mask);
            ws.cost = madd(ws.cost, e, e);
            *d = scale(inv_n, e);
        }
    }

    // Backward: each layer's deltas into its input's, through the weights and tanh's slope.
    for l in (1..layers).rev() {
        let (i_n, o_n) = (s[l], s[l + 1]);
        let (w, _) = layer(params, ws.param_off[l], i_n, o_n);
        let (below, here) = ws.block_delta.split_at_mut(l);
        let (below0, here0) = ws.block_delta0.split_at_mut(l);
        let delta = &here[0][j * o_n..(j + N) * o_n];
        let delta0 = &here0[0][j * o_n..(j + N) * o_n];
        let into = &mut below[l - 1][j * i_n..(j + N) * i_n];
        let into0 = &mut below0[l - 1][j * i_n..(j + N) * i_n];
        let a = &ws.acts[l - 1][j * i_n..(j + N) * i_n];
        let a0 = &ws.base[l - 1][j * i_n..(j + N) * i_n];
        for i in 0..i_n {
            let back = column_times::<N>(w, i, i_n, delta);
            for k in 0..N {
                into[k * i_n + i] = mul(back[k], one_less_square(a[k * i_n + i]));
            }
            if diff {
                // At the output, the baseline's delta is minus the main one.
                let back0 = if l == top {
                    back.map(|b| scale(-1.0, b))
                } else {
                    column_times::<N>(w, i, i_n, delta0)
                };
                for k in 0..N {
                    let d0 = mul(back0[k], one_less_square(a0[k * i_n + i]));
                    // The first layer keeps the sum of both passes' deltas instead (see
                    // `accumulate`).
                    let at = k * i_n + i;
                    into0[at] = if l == 1 { add(into[at], d0) } else { d0 };
                }
            }
        }
    }
}

/// The block's `count` chunks' share of the gradient, summed over the chunks in registers,
/// into the accumulators.
#[inline(always)]
fn accumulate(net: &Mlp, ws: &mut Workspace, count: usize) {
    let s = &net.sizes;
    let layers = s.len() - 1;
    let top = layers - 1;
    let diff = !net.difference_inputs.is_empty();
    for l in 0..layers {
        let (i_n, o_n) = (s[l], s[l + 1]);
        let off = ws.param_off[l];
        let (gw, gb) = ws.grad[off..off + i_n * o_n + o_n].split_at_mut(i_n * o_n);
        let (input, input0) = (&ws.block_in[l], &ws.block_in0[l]);
        let (delta, delta0) = (&ws.block_delta[l], &ws.block_delta0[l]);
        let d = |j: usize, o: usize| delta[j * o_n + o];
        let d0 = |j: usize, o: usize| delta0[j * o_n + o];
        let x = |j: usize, i: usize| input[j * i_n + i];
        let x0 = |j: usize, i: usize| input0[j * i_n + i];
        for o in 0..o_n {
            // A difference network's first layer: the block's sums of δ and of e = δ + δ₀.
            let (mut sd, mut se) = (ZERO, ZERO);
            if diff && l == 0 {
                for j in 0..count {
                    sd = add(sd, d(j, o));
                    se = add(se, d0(j, o));
                }
            }
            for i in 0..i_n {
                let mut acc = ZERO;
                if diff && l == top {
                    for j in 0..count {
                        acc = madd(acc, d(j, o), x(j, i));
                    }
                } else if diff && l == 0 {
                    // Both passes at once: x₀ = x outside the difference inputs, and
                    // `delta0` holds the sum e = δ + δ₀ of the two passes' deltas.
                    match ws.baseline[i] {
                        Some(v) => {
                            for j in 0..count {
                                acc = madd(acc, d(j, o), x(j, i));
                            }
                            acc = add(acc, scale(v, sub(se, sd)));
                        }
                        None => {
                            for j in 0..count {
                                acc = madd(acc, d0(j, o), x(j, i));
                            }
                        }
                    }
                } else {
                    for j in 0..count {
                        acc = madd(acc, d(j, o), x(j, i));
                        if diff {
                            acc = madd(acc, d0(j, o), x0(j, i));
                        }
                    }
                }
                gw[o * i_n + i] = add(gw[o * i_n + i], acc);
            }
            if diff && l == 0 {
                gb[o] = add(gb[o], se);
            } else if !(diff && l == top) {
                let mut acc = ZERO;
                for j in 0..count {
                    acc = add(acc, d(j, o));
                    if diff {
                        acc = add(acc, d0(j, o));
                    }
                }
                gb[o] = add(gb[o], acc);
            }
        }
    }
}

/// Layer `l`'s weights (rows of `o` outputs by `i` inputs) and biases.
#[inline(always)]
fn layer(params: &[f64], off: usize, i: usize, o: usize) -> (&[f64], &[f64]) {
    params[off..off + i * o + o].split_at(i * o)
}

/// out = W·input (+ bias), through tanh when `hidden`, for N chunks side by side: chunk k's
/// outputs are `out[k·o..(k + 1)·o]`.
#[inline(always)]
fn dense<const N: usize>(
    w: &[f64],
    bias: Option<&[f64]>,
    input: &[&[Lane]; N],
    out: &mut [Lane],
    hidden: bool,
) {
    let i_n = input[0].len();
    let o_n = out.len() / N;
    for o in 0..o_n {
        let mut acc = [[bias.map_or(0.0, |b| b[o]); LANES]; N];
        for (i, wv) in w[o * i_n..(o + 1) * i_n].iter().enumerate() {
            for (acc, input) in acc.iter_mut().zip(input) {
                *acc = madd(*acc, [*wv; LANES], input[i]);
            }
        }
        for (k, acc) in acc.iter().enumerate() {
            out[k * o_n + o] = if hidden { tanh_lane(*acc) } else { *acc };
        }
    }
}

/// Column `i` of W (rows of `i_n`) times each of N chunks' deltas (`delta[k·o..(k + 1)·o]`):
/// (Wᵀ·delta)ᵢ.
#[inline(always)]
fn column_times<const N: usize>(w: &[f64], i: usize, i_n: usize, delta: &[Lane]) -> [Lane; N] {
    let o_n = delta.len() / N;
    let mut acc = [ZERO; N];
    for o in 0..o_n {
        let wv = w[o * i_n + i];
        for (k, acc) in acc.iter_mut().enumerate() {
            *acc = madd(*acc, [wv; LANES], delta[k * o_n + o]);
        }
    }
    acc
}

// Lane arithmetic, by value: the compiler keeps each lane array in vector registers.

#[inline(always)]
fn add(a: Lane, b: Lane) -> Lane {
    std::array::from_fn(|k| a[k] + b[k])
}

#[inline(always)]
fn sub(a: Lane, b: Lane) -> Lane {
    std::array::from_fn(|k| a[k] - b[k])
}

#[inline(always)]
fn mul(a: Lane, b: Lane) -> Lane {
    std::array::from_fn(|k| a[k] * b[k])
}

#[inline(always)]
fn scale(s: f64, a: Lane) -> Lane {
    std::array::from_fn(|k| s * a[k])
}

/// acc + a·b, rounded once (a fused multiply-add).
#[inline(always)]
fn madd(acc: Lane, a: Lane, b: Lane) -> Lane {
    std::array::from_fn(|k| a[k].mul_add(b[k], acc[k]))
}

#[inline(always)]
fn one_less_square(a: Lane) -> Lane {
    std::array::from_fn(|k| 1.0 - a[k] * a[k])
}

#[inline(always)]
fn tanh_lane(z: Lane) -> Lane {
    std::array::from_fn(|k| tanh(z[k]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A network with weights large enough to bend its tanh units, and a batch of `n`
    /// samples for it.
    fn case(sizes: &[usize], diff: &[usize], n: usize) -> (Mlp, DMatrix<f64>, DMatrix<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
        let mut net = Mlp::new(sizes, 5).unwrap();
        net.difference_inputs = diff.to_vec();
        for p in net.params.iter_mut() {
            *p += rng.random_range(-0.5..0.5);
        }
        let x = DMatrix::from_fn(sizes[0], n, |_, _| rng.random_range(-2.0..2.0));
        let t = DMatrix::from_fn(net.outputs(), n, |_, _| rng.random_range(-1.0..1.0));
        (net, x, t)
    }

    /// The cost by the plain definition: the network evaluated one sample at a time.
    fn plain_cost(net: &Mlp, x: &DMatrix<f64>, t: &DMatrix<f64>) -> f64 {
        let n = x.ncols();
        let mut c = 0.0;
        for s in 0..n {
            let y = net.eval(x.column(s).as_slice());
            for (k, y) in y.iter().enumerate() {
                c += (y - t[(k, s)]).powi(2);
            }
        }
        0.5 * c / n as f64
    }

    #[test]
    fn the_cost_is_the_plain_one_over_whole_and_partial_blocks() {
        // Identity normalisation: the batch's inputs are the raw ones.
        for (sizes, diff) in [
            (&[8, 40, 3][..], &[3, 4, 5][..]),
            (&[8, 40, 3], &[]),
            (&[4, 6, 5, 3], &[1, 2]),
            (&[3, 2], &[0]),
        ] {
            for n in [1, 7, 8, 33, 100] {
                let (net, x, t) = case(sizes, diff, n);
                let mut g = vec![0.0; net.params.len()];
                let c = cost_and_gradient(
                    &net,
                    &net.params,
                    &Batch::new(&x, &t),
                    &mut Workspace::default(),
                    &mut g,
                );
                let want = plain_cost(&net, &x, &t);
                assert!(
                    (c - want).abs() < 1e-12 * (1.0 + want),
                    "{sizes:?} {diff:?} n={n}: {c} vs {want}"
                );
            }
        }
    }

    #[test]
    fn the_gradient_matches_finite_differences_over_many_blocks() {
        for (sizes, diff) in [
            (&[8, 12, 3][..], &[3, 4, 5][..]),
            (&[4, 6, 5, 3], &[1, 2]),
            (&[4, 6, 5, 3], &[]),
            (&[3, 2], &[0]),
        ] {
            let (net, x, t) = case(sizes, diff, 77);
            let b = Batch::new(&x, &t);
            let mut ws = Workspace::default();
            let mut g = vec![0.0; net.params.len()];
            cost_and_gradient(&net, &net.params, &b, &mut ws, &mut g);
            let mut scratch = vec![0.0; g.len()];
            let h = 1e-6;
            for k in 0..net.params.len() {
                let mut p = net.params.clone();
                p[k] += h;
                let cp = cost_and_gradient(&net, &p, &b, &mut ws, &mut scratch);
                p[k] -= 2.0 * h;
                let cm = cost_and_gradient(&net, &p, &b, &mut ws, &mut scratch);
                let fd = (cp - cm) / (2.0 * h);
                assert!(
                    (fd - g[k]).abs() < 1e-7 * (1.0 + fd.abs()),
                    "{sizes:?} {diff:?} param {k}: {fd} vs {}",
                    g[k]
                );
            }
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let (net, x, t) = case(&[8, 40, 3], &[3, 4, 5], 1001);
        let b = Batch::new(&x, &t);
        let mut ws = Workspace::default();
        let mut want = vec![0.0; net.params.len()];
        let c = cost_and_gradient_with(
            Isa::Baseline,
            &net,
            &net.params,
            &b,
            &mut ws,
            &mut want,
            None,
        );
        let available = Isa::available();
        if available.len() == 1 {
            eprintln!("skipped: this CPU has no wider instruction set than the baseline");
        }
        for isa in available {
            let mut g = vec![0.0; net.params.len()];
            let ci = cost_and_gradient_with(isa, &net, &net.params, &b, &mut ws, &mut g, None);
            assert_eq!(ci.to_bits(), c.to_bits(), "{isa:?} cost");
            assert!(
                g.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{isa:?} gradient"
            );
        }
    }

    #[test]
    fn a_helper_thread_gives_the_same_bits_as_one_thread() {
        // Above and below the size that is worth splitting, for both kinds of network, with
        // weights that change between evaluations.
        for (sizes, diff, n) in [
            (&[8, 40, 3][..], &[3, 4, 5][..], 2001),
            (&[15, 40, 3][..], &[][..], 3000),
            (&[8, 40, 3][..], &[3, 4, 5][..], MIN_SPLIT - 1),
        ] {
            let (net, x, t) = case(sizes, diff, n);
            let b = Batch::new(&x, &t);
            let weights: Vec<Vec<f64>> = (0..3)
                .map(|k| {
                    net.params
                        .iter()
                        .map(|p| p * (1.0 + 0.1 * k as f64))
                        .collect()
                })
                .collect();
            let alone: Vec<(u64, Vec<u64>)> = weights
                .iter()
                .map(|w| {
                    let mut g = vec![0.0; w.len()];
                    let c = cost_and_gradient(&net, w, &b, &mut Workspace::default(), &mut g);
                    (c.to_bits(), g.iter().map(|v| v.to_bits()).collect())
                })
                .collect();
            let helped: Vec<(u64, Vec<u64>)> = with_helper(Isa::best(), &net, &b, |h| {
                let mut ws = Workspace::default();
                weights
                    .iter()
                    .map(|w| {
                        let mut g = vec![0.0; w.len()];
                        let c = cost_and_gradient_with(
                            Isa::best(),
                            &net,
                            w,
                            &b,
                            &mut ws,
                            &mut g,
                            Some(&mut *h),
                        );
                        (c.to_bits(), g.iter().map(|v| v.to_bits()).collect())
                    })
                    .collect()
            });
            assert_eq!(helped, alone, "{sizes:?} on {n} samples");
            // A helper made for another batch is not used, and the result is still right.
            let other = Batch::new(&x, &(&t * 2.0));
            let elsewhere = with_helper(Isa::best(), &net, &other, |h| {
                let mut g = vec![0.0; net.params.len()];
                let c = cost_and_gradient_with(
                    Isa::best(),
                    &net,
                    &weights[0],
                    &b,
                    &mut Workspace::default(),
                    &mut g,
                    Some(h),
                );
                (
                    c.to_bits(),
                    g.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                )
            });
            assert_eq!(elsewhere, alone[0]);
            // And the two halves add up to the cost by its definition.
            let c = f64::from_bits(alone[0].0);
            assert!((c - plain_cost(&net, &x, &t)).abs() < 1e-12 * c.max(1.0));
        }
    }

    #[test]
    fn a_difference_networks_output_bias_has_no_gradient() {
        let (net, x, t) = case(&[8, 12, 3], &[3, 4, 5], 50);
        let mut g = vec![0.0; net.params.len()];
        cost_and_gradient(
            &net,
            &net.params,
            &Batch::new(&x, &t),
            &mut Workspace::default(),
            &mut g,
        );
        assert_eq!(&g[g.len() - 3..], &[0.0; 3]);
    }
}
