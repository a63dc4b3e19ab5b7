//! Saved files read back with independent decoders (image, exr, zip + npyz).

use persp_io::{Array, ArrayData, save_array, save_arrays};

fn ramp(h: usize, w: usize, c: usize) -> Vec<f32> {
    (0..h * w * c).map(|i| i as f32 / (h * w * c - 1) as f32).collect()
}

#[test]
fn png_8_bit_rgb_and_16_bit_gray() {
    let dir = tempfile::tempdir().unwrap();
    let rgb = Array::new("image", vec![3, 5, 3], ArrayData::F32(ramp(3, 5, 3))).unwrap();
    save_array(dir.path().join("a.png"), &rgb).unwrap();
    let back = image::open(dir.path().join("a.png")).unwrap();
    assert_eq!(back.color(), image::ColorType::Rgb8);
    let want: Vec<u8> = ramp(3, 5, 3).iter().map(|v| (v * 255.0).round() as u8).collect();
    assert_eq!(back.as_bytes(), &want[..]);

    let depth = Array::new("depth", vec![4, 2], ArrayData::F32(ramp(4, 2, 1))).unwrap();
    save_array(dir.path().join("d.png"), &depth).unwrap();
    let back = image::open(dir.path().join("d.png")).unwrap();
    assert_eq!(back.color(), image::ColorType::L16);
    let want: Vec<u16> = ramp(4, 2, 1).iter().map(|v| (v * 65535.0).round() as u16).collect();
    assert_eq!(back.into_luma16().into_raw(), want);
}

#[test]
fn exr_channels_hold_the_floats() {
    let dir = tempfile::tempdir().unwrap();
    let (h, w) = (3, 4);
    let arrays = vec![
        Array::new("depth", vec![h, w], ArrayData::F32(ramp(h, w, 1))).unwrap(),
        Array::new("normal", vec![h, w, 3], ArrayData::F32(ramp(h, w, 3))).unwrap(),
        Array::new("tri_id", vec![h, w], ArrayData::I32((0..12).map(|i| i - 1).collect())).unwrap(),
    ];
    let path = dir.path().join("g.exr");
    save_arrays(&path, &arrays).unwrap();
    let image = exr::prelude::read_all_flat_layers_from_file(&path).unwrap();
    let layer = &image.layer_data[0];
    let channel = |name: &str| -> Vec<f32> {
        let ch = layer.channel_data.list.iter().find(|c| c.name.to_string() == name).unwrap_or_else(|| panic!("{name}"));
        ch.sample_data.values_as_f32().collect()
    };
    assert_eq!(channel("depth"), ramp(h, w, 1));
    assert_eq!(channel("normal.Y"), ramp(h, w, 3).into_iter().skip(1).step_by(3).collect::<Vec<_>>());
    assert_eq!(channel("tri_id")[..3], [-1.0, 0.0, 1.0]);
    let mismatched = Array::new("uv", vec![2, 2, 2], ArrayData::F32(vec![0.0; 8])).unwrap();
    let e = save_arrays(dir.path().join("bad.exr"), &[arrays[0].clone(), mismatched]).unwrap_err();
    assert!(e.to_string().contains("unlike the arrays before it"), "{e}");
    assert!(!dir.path().join("bad.exr").exists());
}

#[test]
fn npz_entries_are_npy_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("g.npz");
    let ids = Array::new("tri_id", vec![2, 3], ArrayData::I32(vec![-1, 0, 1, 2, 3, 4])).unwrap();
    let bary = Array::new("bary", vec![2, 3, 3], ArrayData::F32(ramp(2, 3, 3))).unwrap();
    save_arrays(&path, &[ids, bary]).unwrap();
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&path).unwrap()).unwrap();
    let names: Vec<String> = (0..zip.len()).map(|i| zip.by_index(i).unwrap().name().unwrap().to_string()).collect();
    assert_eq!(names, ["tri_id.npy", "bary.npy"]);
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(&mut zip.by_name("tri_id.npy").unwrap(), &mut bytes).unwrap();
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    assert_eq!(npy.shape(), &[2, 3]);
    assert_eq!(npy.into_vec::<i32>().unwrap(), vec![-1, 0, 1, 2, 3, 4]);
}
