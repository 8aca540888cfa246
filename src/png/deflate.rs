//! A zlib stream (RFC 1950) of one dynamic deflate block (RFC 1951) holding only
//! literals, under a Huffman code fitted to the data's byte histogram. For a
//! 16-bit frame's `Sub`-filtered rows, whose bytes have no long runs for
//! `fdeflate` to find but a skewed histogram, this is a quarter smaller than
//! `fdeflate`'s fixed code and several times quicker than zlib's matching. Any
//! inflater reads it: only the standard block format is used.

/// Longest code: 4 codes per step of the bit writer fit its 64 bits (7 left
/// over from the step before, plus 4 × 14).
const MAX_LEN: u8 = 14;

/// End of block, the one symbol past the literals.
const EOB: usize = 256;

/// The literal/length alphabet used: 256 literals and the end of block.
const SYMBOLS: usize = 257;

/// `data` as a zlib stream of literals, unless most of its bytes are zeros:
/// then runs, which this does not code, would be shorter (`None`: the caller
/// uses `fdeflate`, which codes runs of zeros). The exact size is known from
/// the histogram before anything is written, so the output is allocated once.
pub fn zlib_literals(data: &[u8]) -> Option<Vec<u8>> {
    let mut freq = histogram(data);
    if 2 * freq[0] > data.len() as u64 {
        return None;
    }
    freq[EOB] = 1;
    // Two symbols at least, so the code is a complete prefix code.
    freq[0] = freq[0].max(1);
    let lens = code_lengths(&freq, MAX_LEN);
    let codes = canonical(&lens);
    // Per byte: its code (bit-reversed, as deflate emits a Huffman code from
    // its first bit) in the low 16 bits, its length above.
    let table: [u32; 256] = std::array::from_fn(|b| codes[b] | u32::from(lens[b]) << 16);
    let payload: u64 = (0..SYMBOLS).map(|s| freq[s] * u64::from(lens[s])).sum();
    let header_bits = 3 + 5 + 5 + 4 + 19 * 3 + (SYMBOLS as u64 + 2) * 4;
    let bytes = (header_bits + payload).div_ceil(8) as usize;
    let mut w = BitWriter::new(2 + bytes + 4);
    w.bytes(&[0x78, 0x01]);
    block_header(&mut w, &lens);
    let mut quads = data.chunks_exact(4);
    for q in &mut quads {
        let [a, b, c, d] = [q[0], q[1], q[2], q[3]].map(|x| table[x as usize]);
        let (la, lb, lc, ld) = (a >> 16, b >> 16, c >> 16, d >> 16);
        let bits = u64::from(a & 0xFFFF)
            | u64::from(b & 0xFFFF) << la
            | u64::from(c & 0xFFFF) << (la + lb)
            | u64::from(d & 0xFFFF) << (la + lb + lc);
        w.put(bits, la + lb + lc + ld);
    }
    for &x in quads.remainder() {
        let e = table[x as usize];
        w.put(u64::from(e & 0xFFFF), e >> 16);
    }
    w.put(u64::from(codes[EOB]), u32::from(lens[EOB]));
    let mut out = w.finish();
    let mut adler = simd_adler32::Adler32::new();
    adler.write(data);
    out.extend_from_slice(&adler.finish().to_be_bytes());
    Some(out)
}

/// Byte counts, over four tables so consecutive equal bytes do not wait on
/// each other's increment. One count per literal/length symbol.
fn histogram(data: &[u8]) -> [u64; SYMBOLS] {
    let mut t = [[0u32; 256]; 4];
    // Counts stay below 2^32 within each block of 2^32 - 1 quads.
    for block in data.chunks(4 * (u32::MAX as usize / 2)) {
        let mut quads = block.chunks_exact(4);
        for q in &mut quads {
            t[0][q[0] as usize] += 1;
            t[1][q[1] as usize] += 1;
            t[2][q[2] as usize] += 1;
            t[3][q[3] as usize] += 1;
        }
        for &x in quads.remainder() {
            t[0][x as usize] += 1;
        }
    }
    let mut freq = [0u64; SYMBOLS];
    for (b, f) in freq.iter_mut().take(256).enumerate() {
        *f = t.iter().map(|t| u64::from(t[b])).sum();
    }
    freq
}

/// Huffman code lengths for `freq` (0 for a symbol that does not occur), none
/// longer than `limit`: a Huffman code of the counts, and while it is too
/// deep, of the counts halved (rounded up, so none vanishes). Ties are broken
/// by symbol, so the lengths depend on the counts alone. At least two counts
/// must be positive, and `2^limit` at least their number.
fn code_lengths(freq: &[u64], limit: u8) -> Vec<u8> {
    let mut f: Vec<u64> = freq.to_vec();
    loop {
        let lens = huffman(&f);
        if lens.iter().all(|&l| l <= limit) {
            return lens;
        }
        for x in f.iter_mut().filter(|x| **x > 0) {
            *x = x.div_ceil(2);
        }
    }
}

/// The depth of each leaf of a Huffman tree of `freq` (two queues: the leaves
/// sorted, then the merged nodes in the order they are made, which is sorted too).
fn huffman(freq: &[u64]) -> Vec<u8> {
    let mut leaves: Vec<(u64, usize)> = freq
        .iter()
        .enumerate()
        .filter(|(_, f)| **f > 0)
        .map(|(s, &f)| (f, s))
        .collect();
    leaves.sort_unstable();
    let n = leaves.len();
    let mut lens = vec![0u8; freq.len()];
    if n == 1 {
        lens[leaves[0].1] = 1;
        return lens;
    }
    // Nodes: leaves `0..n`, then merged nodes; `parent` of each.
    let mut weight: Vec<u64> = leaves.iter().map(|l| l.0).collect();
    let mut parent = vec![usize::MAX; 2 * n - 1];
    let (mut next_leaf, mut next_node) = (0, n);
    for made in n..2 * n - 1 {
        let mut take = || {
            let leaf_first =
                next_leaf < n && (next_node >= made || weight[next_leaf] <= weight[next_node]);
            if leaf_first {
                next_leaf += 1;
                next_leaf - 1
            } else {
                next_node += 1;
                next_node - 1
            }
        };
        let (a, b) = (take(), take());
        weight.push(weight[a] + weight[b]);
        parent[a] = made;
        parent[b] = made;
    }
    // Depths from the root (the last node) down: a parent is made after its
    // children, so walking back from the root sees parents first.
    let mut depth = vec![0u32; 2 * n - 1];
    for k in (0..2 * n - 2).rev() {
        depth[k] = depth[parent[k]] + 1;
    }
    for (k, &(_, s)) in leaves.iter().enumerate() {
        lens[s] = depth[k].min(u32::from(u8::MAX)) as u8;
    }
    lens
}

/// The canonical codes of RFC 1951 §3.2.2 for these lengths, each bit-reversed
/// (deflate sends a code's first bit first, into the low bit of each byte).
fn canonical(lens: &[u8]) -> Vec<u32> {
    let mut count = [0u32; 16];
    for &l in lens {
        count[l as usize] += 1;
    }
    count[0] = 0;
    let mut next = [0u32; 16];
    let mut code = 0;
    for bits in 1..16 {
        code = (code + count[bits - 1]) << 1;
        next[bits] = code;
    }
    lens.iter()
        .map(|&l| {
            if l == 0 {
                return 0;
            }
            let c = next[l as usize];
            next[l as usize] += 1;
            c.reverse_bits() >> (32 - u32::from(l))
        })
        .collect()
}

/// The block's header: final, dynamic; 257 literal/length codes and 2 distance
/// codes (both length 1, never used: a complete code every inflater takes);
/// the code lengths each sent in 4 bits by a code-length code that gives the
/// lengths 0 to 15 a 4-bit code each (so code `k` is length `k`), in the
/// order RFC 1951 lists them.
fn block_header(w: &mut BitWriter, lens: &[u8]) {
    w.put(1, 1); // BFINAL
    w.put(2, 2); // BTYPE 10: dynamic Huffman codes
    w.put((SYMBOLS - 257) as u64, 5); // HLIT
    w.put(2 - 1, 5); // HDIST
    w.put(19 - 4, 4); // HCLEN
    const ORDER: [usize; 19] = [
        16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15,
    ];
    for s in ORDER {
        w.put(if s < 16 { 4 } else { 0 }, 3);
    }
    let four = |l: u8| u64::from(u32::from(l).reverse_bits() >> 28);
    for &l in lens.iter().take(SYMBOLS) {
        w.put(four(l), 4);
    }
    for _ in 0..2 {
        w.put(four(1), 4);
    }
}

/// Bits into bytes, first bit lowest: each step stores the whole 64-bit
/// accumulator at the first byte not yet complete and moves on by the bytes
/// completed, keeping the bits of the last partial one, without a branch.
struct BitWriter {
    out: Vec<u8>,
    /// Bytes complete in `out`.
    pos: usize,
    acc: u64,
    /// Bits in `acc` (fewer than 8 between steps).
    n: u32,
}

impl BitWriter {
    /// A writer for about `capacity` bytes (it grows if they are more).
    fn new(capacity: usize) -> BitWriter {
        BitWriter {
            out: vec![0; capacity + 8],
            pos: 0,
            acc: 0,
            n: 0,
        }
    }

    /// Whole bytes, from the first bit written (`n` must be 0).
    fn bytes(&mut self, b: &[u8]) {
        debug_assert_eq!(self.n, 0);
        for &x in b {
            self.put(u64::from(x), 8);
        }
    }

    /// Append the low `len` bits of `bits` (`len <= 56`; `bits` has none above).
    #[inline(always)]
    fn put(&mut self, bits: u64, len: u32) {
        if self.pos + 8 > self.out.len() {
            self.out.resize(2 * self.out.len() + 8, 0);
        }
        self.acc |= bits << self.n;
        self.n += len;
        self.out[self.pos..self.pos + 8].copy_from_slice(&self.acc.to_le_bytes());
        let whole = self.n / 8;
        self.pos += whole as usize;
        // `whole` is at most 7, so the shift is below 64.
        self.acc >>= 8 * whole;
        self.n -= 8 * whole;
    }

    /// The bytes, the last one padded with zeros.
    fn finish(mut self) -> Vec<u8> {
        if self.n > 0 {
            self.put(0, 8 - self.n);
        }
        self.out.truncate(self.pos);
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A zlib stream inflated by `miniz_oxide`, an inflater independent of the
    /// `png` crate's.
    fn inflate(z: &[u8]) -> Vec<u8> {
        miniz_oxide::inflate::decompress_to_vec_zlib(z).expect("a valid zlib stream")
    }

    #[test]
    fn streams_inflate_to_their_data() {
        let skewed: Vec<u8> = (0..100_003u32)
            .map(|k| match k % 7 {
                0..=2 => 0,
                3 => 255,
                4 => (k % 5) as u8,
                _ => (k.wrapping_mul(2_654_435_761) >> 24) as u8,
            })
            .collect();
        let all: Vec<u8> = (0..=255).collect();
        for data in [
            Vec::new(),
            vec![7],
            vec![200; 3],
            all.clone(),
            all.repeat(41),
            skewed,
        ] {
            let z = zlib_literals(&data).expect("few zeros");
            assert_eq!(inflate(&z), data, "{} bytes", data.len());
        }
        // Mostly zeros: left to a coder of runs.
        let mut zeros = vec![0u8; 1001];
        assert!(zlib_literals(&zeros).is_none());
        zeros[..501].fill(1);
        assert!(zlib_literals(&zeros).is_some());
    }

    /// Counts that would make a Huffman code deeper than the limit (powers of
    /// two: a chain as deep as there are symbols) are limited, and the code is
    /// still complete.
    #[test]
    fn deep_codes_are_limited_and_complete() {
        let mut freq = vec![0u64; SYMBOLS];
        for (k, f) in freq.iter_mut().enumerate().take(40) {
            *f = 1 << k;
        }
        freq[EOB] = 1;
        assert!(huffman(&freq).iter().any(|&l| l > MAX_LEN));
        let lens = code_lengths(&freq, MAX_LEN);
        assert!(lens.iter().all(|&l| l <= MAX_LEN));
        let kraft: f64 = lens
            .iter()
            .filter(|&&l| l > 0)
            .map(|&l| 0.5f64.powi(l.into()))
            .sum();
        assert_eq!(kraft, 1.0);
        let data: Vec<u8> = (0..40u32)
            .flat_map(|k| std::iter::repeat_n(k as u8, 1 << (k / 2)))
            .collect();
        assert_eq!(inflate(&zlib_literals(&data).unwrap()), data);
    }

    /// The size allocated for is the size written: the payload is the sum of
    /// the counts times their lengths.
    #[test]
    fn the_size_is_known_before_writing() {
        let data: Vec<u8> = (0..9999u32).map(|k| (k * k % 251) as u8).collect();
        let z = zlib_literals(&data).unwrap();
        let mut freq = histogram(&data);
        freq[EOB] = 1;
        freq[0] = freq[0].max(1);
        let lens = code_lengths(&freq, MAX_LEN);
        let bits: u64 = 3
            + 5
            + 5
            + 4
            + 19 * 3
            + 259 * 4
            + (0..SYMBOLS)
                .map(|s| freq[s] * u64::from(lens[s]))
                .sum::<u64>();
        assert_eq!(z.len() as u64, 2 + bits.div_ceil(8) + 4);
    }
}
