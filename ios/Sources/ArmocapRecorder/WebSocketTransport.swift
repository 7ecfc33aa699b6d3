// The live link's socket: URLSessionWebSocketTask, reporting to the LiveSender on the
// capture queue (the sender is not thread-safe; everything about it runs there).
#if canImport(Darwin)
import ArmocapKit
import Foundation

final class WebSocketTransport: NSObject, LiveTransport, URLSessionWebSocketDelegate {
    private let queue: DispatchQueue
    private weak var sender: LiveSender?
    private var session: URLSession!
    private var task: URLSessionWebSocketTask?

    init(sender: LiveSender, queue: DispatchQueue) {
        self.sender = sender
        self.queue = queue
        super.init()
        let delegateQueue = OperationQueue()
        delegateQueue.underlyingQueue = queue
        delegateQueue.maxConcurrentOperationCount = 1
        let configuration = URLSessionConfiguration.ephemeral
        configuration.waitsForConnectivity = false
        configuration.timeoutIntervalForRequest = 5
        session = URLSession(configuration: configuration, delegate: self, delegateQueue: delegateQueue)
    }

    func open(url: String) {
        guard let u = URL(string: url) else {
            queue.async { self.sender?.closed(reason: "bad address \(url)", now: now()) }
            return
        }
        task?.cancel(with: .goingAway, reason: nil)
        let t = session.webSocketTask(with: u)
        t.maximumMessageSize = Wire.maxMessageBytes
        task = t
        t.resume()
        receive(on: t)
    }

    func send(_ message: [UInt8]) {
        guard let t = task else { return }
        t.send(.data(Data(message))) { [weak self] error in
            guard let self else { return }
            self.queue.async {
                guard t === self.task else { return }
                if let error {
                    self.sender?.closed(reason: error.localizedDescription, now: now())
                } else {
                    self.sender?.finishedSending()
                }
            }
        }
    }

    func close() {
        task?.cancel(with: .normalClosure, reason: nil)
        task = nil
    }

    private func receive(on t: URLSessionWebSocketTask) {
        t.receive { [weak self] result in
            guard let self else { return }
            self.queue.async {
                guard t === self.task else { return }
                switch result {
                case .success(.data(let data)):
                    self.sender?.received([UInt8](data), now: now())
                    self.receive(on: t)
                case .success:
                    self.receive(on: t)  // text messages are not part of the protocol
                case .failure(let error):
                    self.sender?.closed(reason: error.localizedDescription, now: now())
                }
            }
        }
    }

    // -- URLSessionWebSocketDelegate (on `queue`) -------------------------------------

    func urlSession(_ session: URLSession, webSocketTask: URLSessionWebSocketTask, didOpenWithProtocol protocol: String?) {
        guard webSocketTask === task else { return }
        sender?.opened(now: now())
    }

    func urlSession(_ session: URLSession, webSocketTask: URLSessionWebSocketTask,
                    didCloseWith closeCode: URLSessionWebSocketTask.CloseCode, reason: Data?) {
        guard webSocketTask === task else { return }
        let text = reason.map { String(decoding: $0, as: UTF8.self) } ?? ""
        sender?.closed(reason: "closed (\(closeCode.rawValue)) \(text)", now: now())
    }

    func urlSession(_ session: URLSession, task: URLSessionTask, didCompleteWithError error: Error?) {
        guard task === self.task, let error else { return }
        sender?.closed(reason: error.localizedDescription, now: now())
    }
}

/// Seconds on the monotonic clock the sender and the writer use.
func now() -> Double { TakeWriter.monotonicSeconds() }
#endif
