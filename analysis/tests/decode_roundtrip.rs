//! The descriptor-driven decoder against an independent encoder: messages encoded by the
//! `foxglove::Encode` derive (prost underneath) decode to the same values, field by field, with
//! the column names of the embedded schema; arbitrary bytes never panic.

use furrow_analysis::read::columns::{Table, Values};
use furrow_analysis::read::schema::layout;
use furrow_analysis::read::wire::{decode_row, Lookup};
use furrow_control::msg::{CommandMsg, GpsFixMsg, PoseMsg, WheelsMsg};
use proptest::prelude::*;

fn schema<T: foxglove::Encode>() -> furrow_analysis::read::schema::Layout {
    let s = T::get_schema().unwrap();
    layout(&s.data, &s.name).unwrap()
}

fn encode<T: foxglove::Encode>(m: &T) -> Vec<u8>
where
    T::Error: std::fmt::Debug,
{
    let mut b = Vec::new();
    m.encode(&mut b).unwrap();
    b
}

fn f(t: &Table, l: &furrow_analysis::read::schema::Layout, name: &str) -> Values {
    let i = l.fields.iter().position(|x| x.name == name).unwrap();
    t.columns[i].clone()
}

proptest! {
    #[test]
    fn pose_and_fix_round_trip(
        seq in any::<u64>(), ns in any::<u64>(), x in any::<f64>(), theta in -10.0..10.0f64,
        source in any::<u32>(), q in 0u32..6, lat in -90.0..90.0f64,
        ticks in any::<i64>(), sat in any::<bool>(),
    ) {
        let l = schema::<PoseMsg>();
        let names: Vec<&str> = l.fields.iter().map(|f| f.name.as_str()).collect();
        prop_assert_eq!(names, ["seq", "valid_ns", "publish_ns", "x", "y", "theta", "v", "omega",
            "var_x", "var_y", "var_theta", "fix_age_s", "slip_left", "slip_right",
            "side_slip_gain", "source"]);
        let m = PoseMsg { seq, valid_ns: ns, publish_ns: ns / 2, x, theta, source, ..Default::default() };
        let mut t = Table::new(&l);
        decode_row(&l, &Lookup::new(&l), &mut t, 7, &encode(&m)).unwrap();
        let Values::U64(s) = f(&t, &l, "seq") else { panic!() };
        prop_assert_eq!(s[0], seq);
        let Values::F64(xs) = f(&t, &l, "x") else { panic!() };
        // Bit for bit (NaN included).
        prop_assert_eq!(xs[0].to_bits(), x.to_bits());
        let Values::F64(th) = f(&t, &l, "theta") else { panic!() };
        prop_assert_eq!(th[0], theta);
        let Values::U32(src) = f(&t, &l, "source") else { panic!() };
        prop_assert_eq!(src[0], source);

        let l = schema::<GpsFixMsg>();
        let g = GpsFixMsg { latitude_deg: lat, quality: q, ..Default::default() };
        let mut t = Table::new(&l);
        decode_row(&l, &Lookup::new(&l), &mut t, 7, &encode(&g)).unwrap();
        let Values::F64(la) = f(&t, &l, "latitude_deg") else { panic!() };
        prop_assert_eq!(la[0], lat);
        let Values::U32(qq) = f(&t, &l, "quality") else { panic!() };
        prop_assert_eq!(qq[0], q);

        let l = schema::<WheelsMsg>();
        let w = WheelsMsg { left_ticks: ticks, right_ticks: -ticks / 3, ..Default::default() };
        let mut t = Table::new(&l);
        decode_row(&l, &Lookup::new(&l), &mut t, 7, &encode(&w)).unwrap();
        let Values::I64(lt) = f(&t, &l, "left_ticks") else { panic!() };
        let Values::I64(rt) = f(&t, &l, "right_ticks") else { panic!() };
        prop_assert_eq!((lt[0], rt[0]), (ticks, -ticks / 3));

        let l = schema::<CommandMsg>();
        let c = CommandMsg { saturated: sat, ..Default::default() };
        let mut t = Table::new(&l);
        decode_row(&l, &Lookup::new(&l), &mut t, 7, &encode(&c)).unwrap();
        let Values::Bool(b) = f(&t, &l, "saturated") else { panic!() };
        prop_assert_eq!(b[0], sat);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let l = schema::<PoseMsg>();
        let mut t = Table::new(&l);
        let before = t.len();
        match decode_row(&l, &Lookup::new(&l), &mut t, 0, &bytes) {
            Ok(()) => prop_assert_eq!(t.len(), before + 1),
            Err(_) => prop_assert_eq!(t.len(), before),
        }
        // Garbage as a schema is an error, not a panic.
        let _ = layout(&bytes, "furrow.PoseMsg");
    }
}
