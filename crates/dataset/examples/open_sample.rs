//! Prints a few broad-vocabulary scenes: `cargo run -p consor-dataset --example open_sample`.
use consor_dataset::{generate_open, OpenConfig};
use consor_knowledge::{Knowledge, Lexicon};

fn main() {
    let scenes = generate_open(
        Knowledge::builtin(),
        Lexicon::builtin(),
        &OpenConfig {
            seed: 7,
            scenes: 12,
        },
    )
    .expect("the shipped data generates");
    for s in &scenes {
        println!("{}", s.id);
        for r in s.scene.receptacles() {
            println!("  {:>22}: {}", r.name, r.objects.join(", "));
        }
        for (o, a) in s.scene.table().iter().zip(&s.answers) {
            let names: Vec<&str> = a
                .iter()
                .map(|&i| s.scene.receptacles()[i].name.as_str())
                .collect();
            println!("  table {o} -> {}", names.join(" | "));
        }
    }
}
