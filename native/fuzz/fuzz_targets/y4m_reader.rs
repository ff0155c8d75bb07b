//! Fuzz the y4m reader with any bytes: frames of the header's size or a typed `Y4mError`,
//! never a panic or an allocation past the header's frame size; a frame read is written
//! and read back at the same size.
#![no_main]

use hrc_station::video::y4m::{Y4mReader, Y4mWriter};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(mut reader) = Y4mReader::from_reader(data) else {
        return;
    };
    let (w, h) = (reader.width(), reader.height());
    let mut frames = 0;
    while let Ok(Some(frame)) = reader.next_frame() {
        assert_eq!((frame.width, frame.height), (w, h));
        assert_eq!(frame.rgb.len(), w as usize * h as usize * 3);
        if frames == 0 {
            let mut out = Y4mWriter::new(Vec::new(), w, h, 30).expect("a read size is writable");
            out.write_frame(&frame.rgb).expect("a read frame is writable");
            let bytes = out.finish().expect("writing to memory");
            let mut again = Y4mReader::from_reader(&bytes[..]).expect("our own header reads");
            let back = again.next_frame().expect("our own frame reads");
            assert_eq!(back.map(|f| f.rgb.len()), Some(frame.rgb.len()));
        }
        frames += 1;
    }
});
