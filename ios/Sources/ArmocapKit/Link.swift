/// The connection to `armocap serve` as a state machine, apart from any socket so it
/// can be tested: the app feeds it events (a socket opened, a message, a close, the
/// clock) and carries out the actions it returns.
///
/// - After `start`, it connects to the pairing's addresses in turn and sends the hello.
/// - `welcome` -> streaming. `deny` for a wrong code stops (the person must fix the
///   code); a deny for another reason (another performer, the address locked out)
///   and every lost connection retry with backoff: 0.5 s doubling to 8 s, 60 s after a
///   lockout, and back to 0.5 s once a connection has streamed.
/// - No welcome within `helloTimeout` s: close and retry.
public struct Link: Sendable {
    public enum State: Equatable, Sendable {
        case idle
        case connecting(address: Int)
        case waitingForWelcome(address: Int, since: Double)
        case streaming(address: Int)
        case waitingToRetry(until: Double)
        /// Stopped until the person changes something (a wrong pairing code).
        case refused(reason: String)
    }

    public enum Event: Equatable, Sendable {
        case start
        case stop
        case opened
        case received(LiveProtocol.ServerMessage)
        case closed(reason: String)
        case tick
    }

    public enum Action: Equatable, Sendable {
        case open(Pairing.Address)
        case send([UInt8])
        case close
        /// Tell the person (a line for the screen).
        case report(String)
    }

    public let pairing: Pairing
    public let hello: [UInt8]
    public var helloTimeout = 5.0
    public var backoffStart = 0.5
    public var backoffMax = 8.0
    public var lockoutWait = 60.0

    public private(set) var state: State = .idle
    public private(set) var attempts = 0
    public private(set) var connections = 0
    private var backoff: Double
    private var nextAddress = 0

    /// `hello`: the message that opens every connection (`LiveProtocol.hello`).
    public init(pairing: Pairing, hello: [UInt8]) {
        self.pairing = pairing
        self.hello = hello
        backoff = backoffStart
    }

    public var isStreaming: Bool { if case .streaming = state { return true } else { return false } }

    /// Feed an event at time `now` (seconds, monotonic); returns what to do.
    public mutating func handle(_ event: Event, now: Double) -> [Action] {
        switch (event, state) {
        case (.start, .idle), (.start, .refused):
            backoff = backoffStart
            return connect()
        case (.start, _):
            return []
        case (.stop, .idle), (.stop, .refused):
            state = .idle
            return []
        case (.stop, .streaming):
            state = .idle
            return [.send(LiveProtocol.bye(reason: "the recorder stopped streaming")), .close]
        case (.stop, _):
            state = .idle
            return [.close]
        case (.opened, .connecting(let a)):
            state = .waitingForWelcome(address: a, since: now)
            return [.send(hello)]
        case (.received(.welcome), .waitingForWelcome(let a, _)):
            state = .streaming(address: a)
            connections += 1
            backoff = backoffStart
            attempts = 0
            return [.report("streaming to \(pairing.addresses[a])")]
        case (.received(.deny(let reason)), .waitingForWelcome):
            // serve's reasons (docs/live-protocol.md); the lockout's also says "wrong pairing codes"
            if reason.contains("too many") {
                return retry(now: now, after: lockoutWait, why: "refused: \(reason)")
            }
            if reason.contains("wrong pairing code") {
                state = .refused(reason: reason)
                return [.close, .report("refused: \(reason); check the code armocap serve printed")]
            }
            return retry(now: now, after: backoff, why: "refused: \(reason)")
        case (.received, _):
            return []
        case (.closed(let reason), .connecting), (.closed(let reason), .waitingForWelcome),
             (.closed(let reason), .streaming):
            return retry(now: now, after: backoff, why: "connection lost (\(reason))", closeFirst: false)
        case (.closed, _):
            return []
        case (.tick, .waitingForWelcome(_, let since)) where now - since >= helloTimeout:
            return retry(now: now, after: backoff, why: "no answer from the server")
        case (.tick, .waitingToRetry(let until)) where now >= until:
            return connect()
        case (.tick, _), (.opened, _):
            return []
        }
    }

    private mutating func connect() -> [Action] {
        let a = nextAddress % pairing.addresses.count
        nextAddress += 1
        attempts += 1
        state = .connecting(address: a)
        return [.open(pairing.addresses[a])]
    }

    private mutating func retry(now: Double, after wait: Double, why: String, closeFirst: Bool = true) -> [Action] {
        state = .waitingToRetry(until: now + wait)
        backoff = min(backoff * 2, backoffMax)
        let line = Action.report("\(why); trying again in \(wait < 10 ? String(format1(wait)) : String(Int(wait))) s")
        return closeFirst ? [.close, line] : [line]
    }
}

private func format1(_ x: Double) -> String {
    let tenths = Int((x * 10).rounded())
    return "\(tenths / 10).\(tenths % 10)"
}
