//! Same seed => bit-identical weights whatever the thread count (rayon pools of 1 and 2
//! threads; burn's flex backend and the gemm kernels run on the current rayon pool).

use usanet::map::{EncodingConfig, MapConfig, Trainer};

use super::{frames, hashed, room, small_config};

/// Every parameter of the trained network, as bits.
fn weights_after(config: &MapConfig, threads: usize, steps: u64) -> Vec<u32> {
    let scene = room();
    let data = frames(&scene);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut t = Trainer::new(config.clone(), &data, &hashed(32)).unwrap();
        t.train(&data, steps, &usanet::progress::Silent, None)
            .unwrap();
        let m = t.model();
        let mut bits = Vec::new();
        let mut push = |v: Vec<f32>| bits.extend(v.into_iter().map(f32::to_bits));
        for l in &m.layers {
            push(l.weight.val().into_data().try_to_vec::<f32>().unwrap());
            if let Some(b) = &l.bias {
                push(b.val().into_data().try_to_vec::<f32>().unwrap());
            }
        }
        if let Some(g) = &m.grid {
            push(g.table.val().into_data().try_to_vec::<f32>().unwrap());
        }
        bits
    })
}

#[test]
fn training_is_bit_identical_across_thread_counts() {
    // Large enough that the parallel paths run: a 4096-sample batch over 8 frames (> 8192
    // cloud points: parallel k-d build), 256-wide layers (multi-threaded gemm).
    for encoding in [EncodingConfig::default(), EncodingConfig::hash_grid()] {
        let config = MapConfig {
            encoding,
            hidden_width: 256,
            samples_per_batch: 4096,
            contrastive_samples: 256,
            frames_per_batch: 8,
            points_per_frame: 4096,
            ..small_config(32)
        };
        let one = weights_after(&config, 1, 3);
        let two = weights_after(&config, 2, 3);
        assert_eq!(one.len(), two.len());
        let differ = one.iter().zip(&two).filter(|(a, b)| a != b).count();
        assert_eq!(
            differ,
            0,
            "{:?}: {differ} of {} weights differ",
            config.encoding,
            one.len()
        );
    }
}
