//! Property-based fuzzing of the scene parser and `--set`: arbitrary input never panics; it either
//! parses or gives a ConfigError naming the file. Bounded case counts keep it to seconds in CI.

use proptest::prelude::*;

use he4sph::config::Scene;

const BASE: &str = "[scene]\nkind = \"cavity\"\n[cavity]\nresolution = 8\n";

const KEYS: &[&str] = &[
    "scene.kind",
    "scene.name",
    "scene.seed",
    "run.end_time",
    "run.max_steps",
    "run.safety",
    "run.precision",
    "run.threads",
    "output.interval",
    "output.checkpoint_every",
    "sph.h_over_dp",
    "sph.riemann",
    "sph.wall_layers",
    "fluid.density",
    "fluid.kinematic_viscosity",
    "cavity.reynolds",
    "cavity.resolution",
    "taylor_green.resolution",
    "nosuch.key",
    "cavity",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in ".{0,400}") {
        if let Err(e) = Scene::parse("fuzz.toml", &text, &[]) {
            prop_assert!(e.to_string().starts_with("fuzz.toml: "));
        }
    }

    #[test]
    fn arbitrary_toml_like_text_never_panics(text in "(\\[[a-z_]{0,12}\\]\n|[a-z_.]{0,16} = [-0-9a-z.\"e+]{0,12}\n){0,12}") {
        let _ = Scene::parse("fuzz.toml", &text, &[]);
    }

    #[test]
    fn arbitrary_sets_never_panic(key in proptest::sample::select(KEYS), value in "[-+0-9a-zA-Z.\"\\[\\]{}=, ]{0,24}") {
        let set = format!("{key}={value}");
        if let Err(e) = Scene::parse("fuzz.toml", BASE, &[set]) {
            prop_assert!(!e.message.is_empty());
        }
    }
}
