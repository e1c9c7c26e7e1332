// Pixel blocks and the lists of them that background fills and shade and resolve read: the
// block layout, the list entries and the words of the shade_grid buffer. Needs `frame`.

// Pixels are shaded in blocks of BLOCK_W x BLOCK_H (SHADE_BLOCK pixels, pixel k of a block at
// (k % BLOCK_W, k / BLOCK_W) from its origin): background lists the blocks that hold any
// geometry, and shade runs over those blocks only (a CPU backend runs every instruction
// of a SIMD group, so pixels of the background would pay for all of shading; uncovered
// pixels inside a listed block do, and get the background's outputs). Blocks whose
// covered pixels show one triangle go on the coherent list, those that show two on the pair
// list and those that show three or four (FEW_MAX) on the few list, all shaded one thread
// per block with each triangle gathered once (the COHERENT variant of shade, and COHERENT
// with PAIRS or FEW, which pick each pixel's triangle); the others are shaded one thread
// per pixel. A 4 x 2 block meets fewer triangles than
// an 8 x 1 one (a shorter perimeter), so more blocks are coherent or pairs and fewer pixels
// are left to the pixel list.
const BLOCK_W: u32 = 4u;
const BLOCK_H: u32 = 2u;
const SHADE_BLOCK: u32 = BLOCK_W * BLOCK_H;
const SHADE_WG: u32 = 64u;      // shade's workgroup size
// Blocks per image row and in the image, and the first pixel (x, y) of block b (row-major).
fn blocks_per_row() -> u32 {
    return (frame.size.x + BLOCK_W - 1u) / BLOCK_W;
}

fn block_count() -> u32 {
    return blocks_per_row() * ((frame.size.y + BLOCK_H - 1u) / BLOCK_H);
}

fn block_origin(b: u32) -> vec2u {
    return vec2u((b % blocks_per_row()) * BLOCK_W, (b / blocks_per_row()) * BLOCK_H);
}

// Pixel k of the block at origin, and whether it lies in the image (blocks at the right and
// bottom edges may stick out).
fn block_pixel(origin: vec2u, k: u32) -> vec2u {
    return origin + vec2u(k % BLOCK_W, k / BLOCK_W);
}

fn in_image(q: vec2u) -> bool {
    return q.x < frame.size.x && q.y < frame.size.y;
}

// The entries of the coherent, pair and few lists, filled by background, give a block's
// index (`block`), the triangles its covered pixels show, in the order its pixels first
// show them, and `pixels`: bit k says whether pixel k of the block is covered, bits
// SHADE_BLOCK + 2k and up which of the block's triangles it shows (shown_triangle; bit
// masks: a CPU backend keeps arrays indexed by a loop counter in memory).
fn shown_triangle(pixels: u32, k: u32) -> u32 {
    return (pixels >> (SHADE_BLOCK + 2u * k)) & 3u;
}
const_assert 3u * SHADE_BLOCK <= 32u;

// An entry of the coherent or the pair list: triangles `first` and `second` (the same one
// twice on the coherent list).
struct CoherentBlock {
    block: u32,
    first: u32,
    second: u32,
    pixels: u32,
}

// An entry of the few list: triangles `tris` (the first again in w for three).
const FEW_MAX: u32 = 4u;
struct FewBlock {
    tris: vec4u,
    block: u32,
    pixels: u32,
}

// words of the shade_grid buffer (background's `dispatch`): per list (pixel blocks, coherent
// blocks, pair blocks, few blocks, and resolve's edge pixels) the grid's x, y, z and the
// list's length. The coherent list fills the coherent_blocks buffer from its start and the
// pair list from its end (a block is on one list at most, so they never meet); shade and
// resolve stop at each list's length.
const GRID_PIXELS: u32 = 0u;
const GRID_COHERENT: u32 = 4u;
const GRID_PAIRS: u32 = 8u;
const GRID_FEW: u32 = 12u;
const GRID_EDGES: u32 = 16u;
const GRID_WORDS: u32 = 20u;
