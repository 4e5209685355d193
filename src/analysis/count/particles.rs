//! Particles of a thresholded image with ImageJ's "Analyze Particles" measures: 8-connected
//! components found in raster order, area as a pixel count, centroid as the mean pixel centre,
//! and the perimeter of the outline that ImageJ's wand traces (corners counted as √2).

/// One particle (blob) of the image.
#[derive(Clone, Debug)]
pub struct Blob {
    /// Pixel count.
    pub area: u64,
    /// Centroid in pixels (x to the right, y down, pixel centres at +0.5).
    pub x: f64,
    pub y: f64,
    /// Traced perimeter (px).
    pub perimeter: f64,
    /// 4π·area/perimeter², at most 1.
    pub circularity: f64,
    /// Row-major indices of the pixels.
    pub pixels: Vec<u32>,
}

/// The 8-connected components of `mask`, in the order a raster scan meets their first pixel.
pub fn blobs(mask: &[bool], width: usize, height: usize) -> Vec<Blob> {
    let mut seen = vec![false; mask.len()];
    let mut out = Vec::new();
    let mut stack: Vec<u32> = Vec::new();
    for y in 0..height {
        for x in 0..width {
            let k = y * width + x;
            if !mask[k] || seen[k] {
                continue;
            }
            let mut pixels = Vec::new();
            seen[k] = true;
            stack.push(k as u32);
            while let Some(p) = stack.pop() {
                pixels.push(p);
                let (px, py) = ((p as usize % width) as i64, (p as usize / width) as i64);
                for dy in -1..=1i64 {
                    for dx in -1..=1i64 {
                        let (nx, ny) = (px + dx, py + dy);
                        if nx < 0 || ny < 0 || nx >= width as i64 || ny >= height as i64 {
                            continue;
                        }
                        let q = ny as usize * width + nx as usize;
                        if mask[q] && !seen[q] {
                            seen[q] = true;
                            stack.push(q as u32);
                        }
                    }
                }
            }
            pixels.sort_unstable();
            let area = pixels.len() as u64;
            let (sx, sy) = pixels.iter().fold((0.0, 0.0), |(a, b), &p| {
                let p = p as usize;
                (a + (p % width) as f64 + 0.5, b + (p / width) as f64 + 0.5)
            });
            let perimeter = traced_perimeter(&outline(mask, width, height, x, y));
            let circularity = if perimeter == 0.0 {
                0.0
            } else {
                (4.0 * std::f64::consts::PI * area as f64 / (perimeter * perimeter)).min(1.0)
            };
            out.push(Blob {
                area,
                x: sx / area as f64,
                y: sy / area as f64,
                perimeter,
                circularity,
                pixels,
            });
        }
    }
    out
}

/// The outline polygon (vertices at pixel corners, only where the direction changes) of the
/// particle whose first raster pixel is (sx, sy): the wand walks from the right end of that run
/// with outside pixels on its left, turning left wherever an 8-connected pixel allows.
pub fn outline(
    mask: &[bool],
    width: usize,
    height: usize,
    sx: usize,
    sy: usize,
) -> Vec<(i64, i64)> {
    let inside = |x: i64, y: i64| {
        x >= 0
            && y >= 0
            && (x as usize) < width
            && (y as usize) < height
            && mask[y as usize * width + x as usize]
    };
    // The pixel `dir` points to from vertex (x, y): 0 → (x, y), 1 → (x, y−1), 2 → (x−1, y−1),
    // 3 → (x−1, y); vertex (x, y) is the top-left corner of pixel (x, y).
    let towards = |x: i64, y: i64, dir: i64| match dir & 3 {
        0 => inside(x, y),
        1 => inside(x, y - 1),
        2 => inside(x - 1, y - 1),
        _ => inside(x - 1, y),
    };
    let mut x = sx as i64;
    while inside(x, sy as i64) {
        x += 1;
    }
    // Pixel (x, sy) is outside and (x−1, sy) inside: start below the vertex, walking down.
    let (start_x, start_y, start_dir) = (x, sy as i64 + 1, 3i64);
    let (mut x, mut y, mut dir) = (start_x, start_y, start_dir);
    let mut pts = Vec::new();
    loop {
        let mut nd = dir + 1;
        while nd >= dir {
            if towards(x, y, nd) {
                break;
            }
            nd -= 1;
        }
        if nd != dir {
            pts.push((x, y));
        }
        match nd & 3 {
            0 => x += 1,
            1 => y -= 1,
            2 => x -= 1,
            _ => y += 1,
        }
        dir = nd;
        if x == start_x && y == start_y && (dir & 3) == start_dir {
            break;
        }
    }
    if pts.first().map(|p| p.0) != Some(x) {
        pts.push((x, y));
    }
    pts
}

/// ImageJ's traced perimeter: the boundary length minus 2 − √2 for each corner that does not
/// follow a corner directly.
pub fn traced_perimeter(p: &[(i64, i64)]) -> f64 {
    let n = p.len();
    if n < 4 {
        return 0.0;
    }
    let (mut sdx, mut sdy, mut corners) = (0i64, 0i64, 0u64);
    let (mut dx1, mut dy1) = (p[0].0 - p[n - 1].0, p[0].1 - p[n - 1].1);
    let mut side1 = dx1.abs() + dy1.abs();
    let mut corner = false;
    for i in 0..n {
        let next = (i + 1) % n;
        let (dx2, dy2) = (p[next].0 - p[i].0, p[next].1 - p[i].1);
        sdx += dx1.abs();
        sdy += dy1.abs();
        let side2 = dx2.abs() + dy2.abs();
        if side1 > 1 || !corner {
            corner = true;
            corners += 1;
        } else {
            corner = false;
        }
        dx1 = dx2;
        dy1 = dy2;
        side1 = side2;
    }
    (sdx + sdy) as f64 - corners as f64 * (2.0 - std::f64::consts::SQRT_2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask(rows: &[&str]) -> (Vec<bool>, usize, usize) {
        let w = rows[0].len();
        let m = rows
            .iter()
            .flat_map(|r| r.chars().map(|c| c == '#'))
            .collect();
        (m, w, rows.len())
    }

    #[test]
    fn single_pixel_and_square_match_imagej_documentation() {
        let (m, w, h) = mask(&["...", ".#.", "..."]);
        let b = blobs(&m, w, h);
        assert_eq!(b.len(), 1);
        assert!((b[0].perimeter - (4.0 - 2.0 * (2.0 - 2f64.sqrt()))).abs() < 1e-12);
        assert_eq!((b[0].x, b[0].y), (1.5, 1.5));
        let (m, w, h) = mask(&["....", ".##.", ".##.", "...."]);
        let b = blobs(&m, w, h);
        assert!((b[0].perimeter - (8.0 - 4.0 * (2.0 - 2f64.sqrt()))).abs() < 1e-12);
        assert_eq!(b[0].area, 4);
    }

    #[test]
    fn diagonal_pixels_are_one_particle_and_order_is_raster() {
        let (m, w, h) = mask(&["#....#", ".#....", "......", "...##."]);
        let b = blobs(&m, w, h);
        assert_eq!(b.len(), 3);
        assert_eq!(b[0].area, 2);
        assert_eq!(b[1].area, 1);
        assert_eq!(b[1].x, 5.5);
        assert_eq!(b[2].area, 2);
    }

    #[test]
    fn a_ring_keeps_its_hole_out_of_the_area() {
        let (m, w, h) = mask(&[".....", ".###.", ".#.#.", ".###.", "....."]);
        let b = blobs(&m, w, h);
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].area, 8);
        // The outer outline of a 3×3 square: 12 edges, 4 corners.
        assert!((b[0].perimeter - (12.0 - 4.0 * (2.0 - 2f64.sqrt()))).abs() < 1e-12);
    }
}
