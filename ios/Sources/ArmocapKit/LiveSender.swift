/// The socket the sender drives: the app implements it with
/// `URLSessionWebSocketTask`, the tests with a fake. It reports back through
/// `LiveSender.opened()`, `received(_:)`, `closed(reason:)` and `finishedSending()`.
public protocol LiveTransport: AnyObject {
    func open(url: String)
    /// Send one binary message; call `finishedSending()` when it has gone.
    func send(_ message: [UInt8])
    func close()
}

/// Streams frames to `armocap serve`: the `Link` state machine, a `SendQueue` that
/// drops the oldest frames when the link falls behind, one message in flight at a
/// time, an optional cap on frames a second, and the counts shown on screen.
///
/// Not thread-safe: call everything from one serial queue (the app uses one
/// `DispatchQueue` for capture callbacks and socket callbacks alike). `now` is seconds
/// on a monotonic clock.
public final class LiveSender {
    public private(set) var link: Link
    public let queue: SendQueue<(seq: Int, frame: TakeFrame)>
    public weak var transport: LiveTransport?
    /// Lines for the screen (the latest state change), newest last.
    public private(set) var log: [String] = []

    /// Frames offered (the camera's), sent, dropped by the queue, held back by the rate cap,
    /// and produced while not connected.
    public private(set) var produced = 0, sent = 0, rateLimited = 0, offline = 0
    public var dropped: Int { queue.dropped }

    private var encoder: FrameEncoder
    private var bucket: TokenBucket?
    private var inFlight = false
    private var control: [[UInt8]] = []

    /// `maxRate`: frames a second at most (nil: every frame); `capacity`: frames queued at most.
    public init(pairing: Pairing, header: TakeHeader, client: String, capacity: Int = 30, maxRate: Double? = nil) {
        link = Link(pairing: pairing, hello: LiveProtocol.hello(header, code: pairing.code, client: client))
        queue = SendQueue(capacity: capacity)
        encoder = FrameEncoder(joints: header.jointCount)
        bucket = maxRate.map { TokenBucket(rate: $0, burst: 2) }
    }

    public func start(now: Double) { run(link.handle(.start, now: now)) }
    public func stop(now: Double) { run(link.handle(.stop, now: now)); _ = queue.removeAll() }

    /// A new frame from the camera. It gets the next sequence number whether or not it
    /// is sent, so the server counts what the phone could not send.
    public func offer(_ frame: TakeFrame, now: Double) {
        let seq = produced
        produced += 1
        guard link.isStreaming else { offline += 1; return }
        if var b = bucket {
            let ok = b.take(now: now)
            bucket = b
            guard ok else { rateLimited += 1; return }
        }
        queue.push((seq, frame))
        pump()
    }

    /// `calibrate` or `zero`, sent ahead of the frames waiting.
    public func send(_ command: LiveProtocol.Command) {
        guard link.isStreaming else { return }
        control.append(LiveProtocol.command(command))
        pump()
    }

    // -- from the transport ---------------------------------------------------------

    public func opened(now: Double) { run(link.handle(.opened, now: now)) }

    public func received(_ message: [UInt8], now: Double) {
        guard let m = try? LiveProtocol.serverMessage(message) else { return }
        run(link.handle(.received(m), now: now))
        pump()
    }

    public func closed(reason: String, now: Double) {
        inFlight = false
        control.removeAll()
        _ = queue.removeAll()  // stale by the time a new connection is up
        run(link.handle(.closed(reason: reason), now: now))
    }

    public func finishedSending() {
        inFlight = false
        pump()
    }

    /// The clock: timeouts and retries (the app calls it a few times a second).
    public func tick(now: Double) { run(link.handle(.tick, now: now)) }

    private func pump() {
        guard !inFlight, link.isStreaming, let t = transport else { return }
        var message: [UInt8]? = control.isEmpty ? nil : control.removeFirst()
        if message == nil, let (seq, frame) = queue.pop() {
            message = try? encoder.encode(frame, seq: seq)
            if message != nil { sent += 1 }
        }
        guard let m = message else { return }
        inFlight = true
        t.send(m)
    }

    private func run(_ actions: [Link.Action]) {
        for a in actions {
            switch a {
            case .open(let address):
                inFlight = false
                transport?.open(url: address.url)
            case .send(let bytes):
                // the hello goes out at once, ahead of anything queued
                inFlight = true
                transport?.send(bytes)
            case .close:
                transport?.close()
            case .report(let line):
                log.append(line)
                if log.count > 20 { log.removeFirst(log.count - 20) }
            }
        }
    }
}
