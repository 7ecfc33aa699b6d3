/// A token bucket: at most `rate` events a second on average, bursts of `burst`.
/// The app caps the frames it streams with it (a slow Wi-Fi can take 30 of the
/// camera's 60 a second) and the recording is unaffected.
public struct TokenBucket: Sendable {
    public let rate: Double
    public let burst: Double
    private var tokens: Double
    private var last: Double?

    public init(rate: Double, burst: Double) {
        precondition(rate > 0 && burst >= 1, "rate > 0 and burst >= 1")
        self.rate = rate
        self.burst = burst
        tokens = burst
    }

    /// Takes a token at time `now` (seconds) if there is one.
    public mutating func take(now: Double) -> Bool {
        if let l = last { tokens = min(burst, tokens + max(0, now - l) * rate) }
        last = now
        guard tokens >= 1 else { return false }
        tokens -= 1
        return true
    }
}

/// Events a second over the last `window` seconds (the frame rate on screen).
public struct RateMeter: Sendable {
    public let window: Double
    private var times: [Double] = []

    public init(window: Double = 1) { self.window = window }

    public mutating func record(_ now: Double) {
        times.append(now)
        if let first = times.first, now - first > window { times.removeAll { now - $0 > window } }
    }

    /// The rate at `now`: events within the window, per second.
    public func rate(now: Double) -> Double {
        Double(times.filter { now - $0 <= window }.count) / window
    }
}
