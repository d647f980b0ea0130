fn main() {
    let b = std::fs::read(std::env::args().nth(1).unwrap()).unwrap();
    use image::ImageDecoder;
    let mut d = image::ImageReader::with_format(std::io::Cursor::new(&b), image::ImageFormat::Jpeg).into_decoder().unwrap();
    let raw = d.exif_metadata().unwrap().unwrap();
    let e = exif::Reader::new().read_raw(raw).unwrap();
    for f in e.fields() { println!("{:?} {:?} {:?}", f.tag, f.ifd_num, f.value); }
}
