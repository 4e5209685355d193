//! Automatic thresholds on a 256-bin histogram, as ImageJ computes them (SPEC §7):
//! "Default" (ImageJ's variant of IsoData, Ridler & Calvard, IEEE Trans. SMC-8, 630 (1978), with
//! the dominant bin clipped), "IsoData" (the plain intermeans iteration) and Otsu's between-class
//! variance maximum (Otsu, IEEE Trans. SMC-9, 62 (1979)).

/// How the threshold level is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    Default,
    Otsu,
    IsoData,
    /// A fixed level 0–255.
    Level(u8),
}

impl Method {
    /// Parses `default`, `otsu`, `isodata` or a level 0–255.
    pub fn parse(s: &str) -> Option<Method> {
        match s.to_ascii_lowercase().as_str() {
            "default" => Some(Method::Default),
            "otsu" => Some(Method::Otsu),
            "isodata" => Some(Method::IsoData),
            n => n.parse::<u8>().ok().map(Method::Level),
        }
    }

    pub fn name(&self) -> String {
        match self {
            Method::Default => "Default".into(),
            Method::Otsu => "Otsu".into(),
            Method::IsoData => "IsoData".into(),
            Method::Level(n) => n.to_string(),
        }
    }
}

pub fn histogram(grey: &[u8]) -> [u64; 256] {
    let mut h = [0u64; 256];
    for &g in grey {
        h[g as usize] += 1;
    }
    h
}

/// The level: objects are the pixels above it with `dark` (bright objects on a dark
/// background), at or below it without.
pub fn level(method: Method, hist: &[u64; 256]) -> u8 {
    match method {
        Method::Default => ij_default(hist),
        Method::Otsu => otsu(hist),
        Method::IsoData => isodata(hist),
        Method::Level(n) => n,
    }
}

/// ImageJ's "Default": if the most populated bin holds more than twice the next one, it is cut to
/// 1.5 times that one; the two end bins are ignored; then g steps up from the lowest non-empty bin
/// until g + 1 exceeds the midpoint of the means below and above g.
pub fn ij_default(hist: &[u64; 256]) -> u8 {
    let mut h = *hist;
    let mode = (0..256).fold(0, |m, i| if h[i] > h[m] { i } else { m });
    let second = (0..256)
        .filter(|&i| i != mode)
        .map(|i| h[i])
        .max()
        .unwrap_or(0);
    if h[mode] > 2 * second && second != 0 {
        h[mode] = (second as f64 * 1.5) as u64;
    }
    h[0] = 0;
    h[255] = 0;
    let Some(min) = (0..256).find(|&i| h[i] > 0) else {
        return 128;
    };
    let max = (0..256).rev().find(|&i| h[i] > 0).unwrap_or(min);
    if min >= max {
        return 128;
    }
    let mut moving = min;
    let mut result;
    loop {
        let (mut s1, mut s2, mut s3, mut s4) = (0.0, 0.0, 0.0, 0.0);
        for (i, &c) in h.iter().enumerate().take(moving + 1).skip(min) {
            s1 += i as f64 * c as f64;
            s2 += c as f64;
        }
        for (i, &c) in h.iter().enumerate().take(max + 1).skip(moving + 1) {
            s3 += i as f64 * c as f64;
            s4 += c as f64;
        }
        result = (s1 / s2 + s3 / s4) / 2.0;
        moving += 1;
        if !((moving + 1) as f64 <= result && moving < max - 1) {
            break;
        }
    }
    result.round().clamp(0.0, 255.0) as u8
}

/// Otsu: the level k (1–254) that maximises the between-class variance; ties go to the higher k.
pub fn otsu(hist: &[u64; 256]) -> u8 {
    let n: f64 = hist.iter().map(|&c| c as f64).sum();
    let s: f64 = hist
        .iter()
        .enumerate()
        .map(|(k, &c)| k as f64 * c as f64)
        .sum();
    let (mut sk, mut n1) = (0.0, hist[0] as f64);
    let (mut best, mut kstar) = (0.0, 0usize);
    for (k, &c) in hist.iter().enumerate().take(255).skip(1) {
        sk += k as f64 * c as f64;
        n1 += c as f64;
        let denom = n1 * (n - n1);
        let bcv = if denom != 0.0 {
            let num = (n1 / n) * s - sk;
            num * num / denom
        } else {
            0.0
        };
        if bcv >= best {
            best = bcv;
            kstar = k;
        }
    }
    kstar as u8
}

/// The intermeans iteration: the first g, from just above the lowest non-empty bin, that equals
/// the rounded midpoint of the (integer) means at or below g and above it.
pub fn isodata(hist: &[u64; 256]) -> u8 {
    let Some(first) = (1..256).find(|&i| hist[i] > 0) else {
        return 0;
    };
    let mut g = first + 1;
    while g <= 254 {
        let (mut l, mut tl) = (0u64, 0u64);
        for (i, &c) in hist.iter().enumerate().take(g + 1) {
            tl += c;
            l += c * i as u64;
        }
        let (mut hh, mut th) = (0u64, 0u64);
        for (i, &c) in hist.iter().enumerate().skip(g + 1) {
            th += c;
            hh += c * i as u64;
        }
        if tl > 0 && th > 0 {
            let (l, hh) = (l / tl, hh / th);
            if g as f64 == ((l + hh) as f64 / 2.0).round() {
                return g as u8;
            }
        }
        g += 1;
    }
    0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_peaks(a: usize, na: u64, b: usize, nb: u64) -> [u64; 256] {
        let mut h = [0u64; 256];
        h[a] = na;
        h[b] = nb;
        h
    }

    #[test]
    fn default_splits_two_peaks_in_the_middle() {
        let t = ij_default(&two_peaks(60, 500, 180, 400));
        assert!((118..=122).contains(&t), "{t}");
    }

    #[test]
    fn default_clips_a_dominant_background() {
        // The background bin is cut to 1500: the mean below (20·1500 + 60·1000)/2500 = 36 and the
        // mean above 200 meet at 118. Unclipped, the mean below would be 20.4 and the level 110.
        let mut h = two_peaks(20, 100_000, 200, 1000);
        h[60] = 1000;
        assert_eq!(ij_default(&h), 118);
    }

    #[test]
    fn otsu_separates_classes() {
        let t = otsu(&two_peaks(50, 300, 150, 300));
        assert!((50..150).contains(&t), "{t}");
    }

    #[test]
    fn parse_names_and_levels() {
        assert_eq!(Method::parse("Otsu"), Some(Method::Otsu));
        assert_eq!(Method::parse("77"), Some(Method::Level(77)));
        assert_eq!(Method::parse("300"), None);
        assert_eq!(Method::parse("triangle"), None);
    }
}
