//! Process CPU time, for benches on a shared machine: unlike wall time it
//! leaves out the time the machine gives to other processes.

/// CPU seconds (user + system) this process has used so far.
pub fn process_cpu_secs() -> f64 {
    // SAFETY: getrusage writes into the struct we pass and reads nothing.
    let ru = unsafe {
        let mut ru = std::mem::zeroed::<libc::rusage>();
        libc::getrusage(libc::RUSAGE_SELF, &mut ru);
        ru
    };
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(ru.ru_utime) + secs(ru.ru_stime)
}
