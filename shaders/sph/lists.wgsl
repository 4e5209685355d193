// The neighbour lists, split over NBR_PARTS buffers so that no binding passes the adapter's
// `max_storage_buffer_binding_size`: slot k of particle i (slot 0 the count, then the neighbours)
// is word (k mod S) · n + i of part k / S, S = `part_slots` (appended after a pass that declares
// nbr0 … nbr3).

fn neighbour(k: u32, i: u32) -> u32 {
    let part = k / P.part_slots;
    let at = (k - part * P.part_slots) * P.n + i;
    if (part == 0u) {
        return nbr0[at];
    }
    if (part == 1u) {
        return nbr1[at];
    }
    if (part == 2u) {
        return nbr2[at];
    }
    return nbr3[at];
}
