import Foundation

/// The frames waiting to be sent, bounded: when the link is slower than the camera,
/// the oldest frames are dropped (and counted) rather than let the stream fall behind
/// real time. Safe to use from the capture thread and the network thread.
public final class SendQueue<Element>: @unchecked Sendable {
    public let capacity: Int
    private var items: [Element?]
    private var head = 0
    private var count_ = 0
    private var dropped_ = 0
    private let lock = NSLock()

    /// `capacity`: frames held at most (the app uses 30: half a second at 60 fps).
    public init(capacity: Int) {
        precondition(capacity > 0, "a queue holds at least one element")
        self.capacity = capacity
        items = [Element?](repeating: nil, count: capacity)
    }

    /// Adds `e` at the back; if full, drops the front (oldest). Returns the element
    /// dropped, if any (the sender skips its sequence number).
    @discardableResult
    public func push(_ e: Element) -> Element? {
        lock.lock(); defer { lock.unlock() }
        var out: Element? = nil
        if count_ == capacity {
            out = items[head]
            head = (head + 1) % capacity
            count_ -= 1
            dropped_ += 1
        }
        items[(head + count_) % capacity] = e
        count_ += 1
        return out
    }

    /// The oldest element, removed; nil when empty.
    public func pop() -> Element? {
        lock.lock(); defer { lock.unlock() }
        guard count_ > 0 else { return nil }
        let e = items[head]
        items[head] = nil
        head = (head + 1) % capacity
        count_ -= 1
        return e
    }

    /// Drops everything waiting (a lost connection: stale frames are not worth sending).
    public func removeAll() -> Int {
        lock.lock(); defer { lock.unlock() }
        let n = count_
        items = [Element?](repeating: nil, count: capacity)
        head = 0
        count_ = 0
        return n
    }

    public var count: Int { lock.lock(); defer { lock.unlock() }; return count_ }
    /// Elements dropped because the queue was full, since it was made.
    public var dropped: Int { lock.lock(); defer { lock.unlock() }; return dropped_ }
}
