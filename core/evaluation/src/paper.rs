//! The paper's evaluation (TacDiffusion, Table of success rates): what the report prints beside
//! each cell. Success in % over 50 poses x 2 trials, the diffusion policies with the DS filter.

/// The paper's objects, in its column order: (config object name, column title).
pub const OBJECTS: [(&str, &str); 5] =
    [("cuboid", "Cuboid"), ("key", "Key"), ("cyl-s", "Cyl-S"), ("cyl-l", "Cyl-L"), ("prism", "Prism")];

/// The object every policy was trained on; the others are novel.
pub const TRAINED_OBJECT: &str = "cuboid";

/// Success [%] per row and object (Cuboid, Key, Cyl-S, Cyl-L, Prism).
pub const SUCCESS: [(&str, [f64; 5]); 5] = [
    ("DF1", [90.0, 99.0, 86.0, 85.0, 40.0]),
    ("DF2", [79.0, 94.0, 87.0, 90.0, 79.0]),
    ("DF3", [98.0, 99.0, 97.0, 96.0, 91.0]),
    ("DF4", [73.0, 85.0, 90.0, 66.0, 85.0]),
    ("expert", [92.0, 94.0, 61.0, 82.0, 96.0]),
];

/// The paper's average over the novel objects, as it prints it [%].
pub const NOVEL_AVERAGE: [(&str, f64); 5] =
    [("DF1", 77.5), ("DF2", 87.5), ("DF3", 95.7), ("DF4", 81.5), ("expert", 83.3)];

/// How much removing the filter lowered the success rate overall [percentage points].
pub const FILTER_DROP_PP: f64 = 9.15;

/// The paper's inference rates [Hz] of DF1..DF4 (RTX 3090).
pub const RATES_HZ: [(&str, f64); 4] = [("DF1", 503.8), ("DF2", 297.5), ("DF3", 141.8), ("DF4", 51.2)];

/// Whether `object` is one of the paper's novel objects (not the one it trained on).
pub fn is_novel(object: &str) -> bool {
    object != TRAINED_OBJECT && OBJECTS.iter().any(|(o, _)| *o == object)
}

/// The paper's success [%] of `row` on `object`, when it reports one.
pub fn success(row: &str, object: &str) -> Option<f64> {
    let col = OBJECTS.iter().position(|(o, _)| *o == object)?;
    SUCCESS.iter().find(|(r, _)| *r == row).map(|(_, v)| v[col])
}

/// The paper's novel-object average of `row`.
pub fn novel_average(row: &str) -> Option<f64> {
    NOVEL_AVERAGE.iter().find(|(r, _)| *r == row).map(|(_, v)| *v)
}

/// The column title of `object` (the paper's, or the name itself).
pub fn title(object: &str) -> String {
    OBJECTS.iter().find(|(o, _)| *o == object).map_or_else(|| object.to_string(), |(_, t)| t.to_string())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_printed_averages_are_the_means_of_the_novel_objects() {
        for (row, v) in super::SUCCESS {
            let mean = v[1..].iter().sum::<f64>() / 4.0;
            let printed = super::novel_average(row).unwrap_or(f64::NAN);
            assert!((mean - printed).abs() < 0.06, "{row}: {mean} vs {printed}");
        }
    }
}
