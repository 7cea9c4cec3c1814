//! Watches a job's websocket and prints what arrives: JSON messages as they are, binary
//! snapshot frames as a one-line summary. Usage: `watch ws://HOST:PORT/api/v1/jobs/ID/stream`.

use futures_util::StreamExt;
use tokio_tungstenite::tungstenite::Message;

#[tokio::main(flavor = "current_thread")]
async fn main() -> Result<(), Box<dyn std::error::Error>> {
    let url = std::env::args().nth(1).ok_or("usage: watch ws://HOST:PORT/api/v1/jobs/ID/stream")?;
    let (mut socket, _) = tokio_tungstenite::connect_async(url.as_str()).await?;
    while let Some(message) = socket.next().await {
        match message? {
            Message::Text(text) => println!("{text}"),
            Message::Binary(bytes) => match grainflow_api::decode_frame(&bytes) {
                Ok(frame) => {
                    let names: Vec<&str> = frame.fields.iter().map(|(n, _)| n.as_str()).collect();
                    println!(
                        "frame t={:.4} s step={} particles={} fields={names:?}",
                        frame.time_s,
                        frame.step,
                        frame.positions.len()
                    );
                }
                Err(e) => eprintln!("bad frame: {e}"),
            },
            Message::Close(_) => {}
            _ => {}
        }
    }
    Ok(())
}
