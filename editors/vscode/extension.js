// The swarmspec extension: the grammar and language configuration are declared in
// package.json; this starts the language server (`swarmspec lsp`, over stdio) for .swarm files.
"use strict";

const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace
    .getConfiguration("swarmspec")
    .get("server.command", ["swarmspec", "lsp"]);
  client = new LanguageClient(
    "swarmspec",
    "swarmspec",
    { command, args },
    { documentSelector: [{ scheme: "file", language: "swarm" }] }
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
